"""Publishing to the Hugging Face Hub, against a local stand-in (tests/hub_stub): LeRobot's own push at
the end of lerobot-train, the plugin's push command for an existing checkpoint, and loading back by
repo id from a populated hub cache with HF_HUB_OFFLINE=1."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import make_dataset

sys.path.insert(0, str(Path(__file__).parent / "hub_stub"))
import local_hub  # noqa: E402

pytestmark = pytest.mark.slow  # subprocess runs of the CLIs / trainers

BIN = Path(sys.executable).parent
REPO = "someone/primenet-hopper-test"
EXPECTED_FILES = {
    "README.md",
    "config.json",
    "model.safetensors",
    "train_config.json",
    "policy_preprocessor.json",
    "policy_preprocessor_step_4_normalizer_processor.safetensors",
    "policy_postprocessor.json",
    "policy_postprocessor_step_0_unnormalizer_processor.safetensors",
}
ENV = ["--env.type=mujoco_pomdp", "--env.task=Hopper-v5", "--env.episode_length=10", "--env.render_every=0"]


def run(cmd, cwd, extra_env=None, check=True):
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "PYTHONPATH": "", **(extra_env or {})}
    result = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    if check:
        assert result.returncode == 0, f"{cmd} failed:\n{result.stdout[-2000:]}\n{result.stderr[-5000:]}"
    return result


def train_command(work: Path, *extra: str) -> list[str]:
    return [
        str(BIN / "lerobot-train"),
        "--policy.type=primenet",
        "--policy.device=cpu",
        "--dataset.repo_id=test/tiny",
        f"--dataset.root={work / 'dataset'}",
        "--dataset.use_imagenet_stats=false",
        *ENV,
        "--steps=3",
        "--batch_size=8",
        "--save_freq=3",
        "--env_eval_freq=0",
        "--num_workers=0",
        "--wandb.enable=false",
        f"--output_dir={work / 'train'}",
        *extra,
    ]


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    """``lerobot-train --policy.push_to_hub=true`` (in this process) into a local stand-in hub."""
    from primenet_test_utils import lerobot_script

    work = tmp_path_factory.mktemp("hub")
    make_dataset(work / "dataset", n_episodes=2, episode_length=20)
    hub = work / "hub"
    local_hub.install(hub)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(work)
        flags = train_command(work, "--policy.push_to_hub=true", f"--policy.repo_id={REPO}")[1:]
        lerobot_script(patch, "lerobot-train", flags)
    return work, hub / REPO


def test_lerobot_train_pushes_the_exact_file_set_with_the_plugin_card(pushed):
    _, repo = pushed
    assert {p.name for p in repo.iterdir()} == EXPECTED_FILES
    card = (repo / "README.md").read_text()
    assert "pip install lerobot_policy_primenet" in card
    assert "@inproceedings{wen2022fighting" in card and "Fighting Fire with Fire" in card
    assert f"--policy.path={REPO}" in card and "--dataset.repo_id=test/tiny" in card
    assert json.loads((repo / "config.json").read_text())["type"] == "primenet"


def test_policy_loads_back_by_repo_id_from_the_hub_cache(pushed, tmp_path):
    work, repo = pushed
    cache = tmp_path / "hf_cache"
    local_hub.populate_cache(repo, REPO, cache)
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={REPO}",
            "--policy.device=cpu",
            *ENV,
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
        extra_env={"HF_HUB_CACHE": str(cache)},
    )
    assert json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]["n_episodes"] == 1


def test_push_command_uploads_an_existing_checkpoint_with_metrics(pushed, tmp_path, monkeypatch):
    from lerobot_primenet.hub.push import push_checkpoint

    work, _ = pushed
    local_hub.install(tmp_path / "hub")
    eval_info = {"overall": {"avg_sum_reward": 1234.5, "pc_success": 80.0, "n_episodes": 10}}
    push_checkpoint(work / "train/checkpoints/last/pretrained_model", "someone/after-the-fact", eval_info)
    repo = tmp_path / "hub/someone/after-the-fact"
    assert {p.name for p in repo.iterdir()} == EXPECTED_FILES
    card = (repo / "README.md").read_text()
    assert "| avg_sum_reward | 1234.5 |" in card and "| pc_success | 80.0 |" in card
    assert card.index("pip install lerobot_policy_primenet") < card.index("lerobot-eval")


def test_push_without_repo_id_fails_before_training(tmp_path, monkeypatch):
    from primenet_test_utils import lerobot_script

    make_dataset(tmp_path / "dataset", n_episodes=1, episode_length=10)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="'repo_id' argument missing"):
        lerobot_script(monkeypatch, "lerobot-train", train_command(tmp_path, "--policy.push_to_hub=true")[1:])
    assert not (tmp_path / "train/checkpoints").exists()


def test_card_generation_needs_no_network(state_dataset):
    from primenet_test_utils import build_policy

    from lerobot_primenet.common.model_card import build_model_card

    policy, _, _ = build_policy(state_dataset, "keyframe")
    card = build_model_card(policy, "test/tiny", dataset_meta=state_dataset.meta)
    assert "KeyFrame" in str(card) and "wen2021keyframe" in str(card)
    assert card.data.to_dict()["library_name"] == "lerobot"
