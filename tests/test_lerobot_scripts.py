"""Every method through LeRobot's own entry points, `lerobot-train` and `lerobot-eval`, with their command
lines, in this process (the per-method checks). That a fresh process finds the plugin by itself is
test_cli.py's job."""

from __future__ import annotations

import json

import pytest
from primenet_test_utils import lerobot_script

from lerobot_primenet.policies import METHODS

SHORT_ENV = [
    "--env.type=mujoco_pomdp",
    "--env.task=Hopper-v5",
    "--env.episode_length=10",
    "--env.render_every=0",
]


@pytest.mark.parametrize("policy_type", list(METHODS))
def test_every_method_trains_and_evaluates_on_a_hopper_pomdp_dataset_through_lerobots_scripts(
    tmp_path, monkeypatch, hopper_pomdp_dataset, policy_type
):
    monkeypatch.chdir(tmp_path)
    lerobot_script(
        monkeypatch,
        "lerobot-train",
        [
            f"--policy.type={policy_type}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=test/tiny",
            f"--dataset.root={hopper_pomdp_dataset}",
            "--dataset.use_imagenet_stats=false",
            "--steps=2",
            "--batch_size=8",
            "--save_freq=2",
            "--env_eval_freq=0",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
    )
    checkpoint = tmp_path / "train/checkpoints/last/pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == policy_type
    lerobot_script(
        monkeypatch,
        "lerobot-eval",
        [
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            *SHORT_ENV,
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    assert json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]["n_episodes"] == 1


def test_lerobot_train_saves_the_fused_adam_preset_and_resumes_with_it(
    tmp_path, monkeypatch, hopper_pomdp_dataset
):
    monkeypatch.chdir(tmp_path)
    checkpoint = train_primenet_briefly(monkeypatch, tmp_path, "test/tiny", [], hopper_pomdp_dataset)
    config = checkpoint / "train_config.json"
    saved = json.loads(config.read_text())["optimizer"]
    assert saved["type"] == "fused_adam" and saved["fused"] is True
    lerobot_script(monkeypatch, "lerobot-train", [f"--config_path={config}", "--resume=true", "--steps=6"])
    groups = json.loads(
        (tmp_path / "train/checkpoints/last/training_state/optimizer_param_groups.json").read_text()
    )
    assert (tmp_path / "train/checkpoints/000006").is_dir() and groups[0]["fused"] is True


def test_the_plugin_is_imported_from_where_it_was_installed():
    """Under `make test` the package is installed with a plain (non-editable) `pip install .`; the suite
    must test that copy, not the source tree."""
    import os
    import sysconfig
    from pathlib import Path

    import lerobot_primenet

    location = Path(lerobot_primenet.__file__)
    if os.environ.get("PRIMENET_EXPECT_INSTALLED") == "1":
        assert Path(sysconfig.get_paths()["purelib"]) in location.parents, location


def train_primenet_briefly(monkeypatch, tmp_path, repo_id: str, policy_flags: list[str], dataset_root=None):
    """Three `lerobot-train` steps of PrimeNet on the dataset at ``dataset_root`` (default
    ``tmp_path / "dataset"``); its checkpoint."""
    lerobot_script(
        monkeypatch,
        "lerobot-train",
        [
            "--policy.type=primenet",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            *policy_flags,
            f"--dataset.repo_id={repo_id}",
            f"--dataset.root={dataset_root or tmp_path / 'dataset'}",
            "--dataset.use_imagenet_stats=false",
            "--steps=3",
            "--batch_size=4",
            "--save_freq=3",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
    )
    return tmp_path / "train/checkpoints/last/pretrained_model"


def test_driving_image_policy_trains_with_lerobot_train_and_drives_in_lerobot_eval(
    tmp_path, monkeypatch, capsys
):
    """PrimeNet with the small-CNN image backbone on a tiny recorded driving dataset (7-frame history
    of grayscale frames), then one short `lerobot-eval` episode in the `urban_driving` env type."""
    pytest.importorskip("highway_env")
    from primenet_test_utils import record_driving

    from lerobot_primenet import diagnostics

    record_driving(
        tmp_path / "dataset",
        "test/drive",
        80,
        episode_length=40,
        action_noise_std=0.4,
        action_noise_fraction=0.1,
    )
    monkeypatch.chdir(tmp_path)
    checkpoint = train_primenet_briefly(
        monkeypatch, tmp_path, "test/drive", ["--policy.n_obs_steps=7", "--policy.image_backbone=small_cnn"]
    )
    config = json.loads((checkpoint / "config.json").read_text())
    assert config["input_features"]["observation.images.top"]["shape"] == [1, 64, 128]
    lerobot_script(
        monkeypatch,
        "lerobot-eval",
        [
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            "--env.type=urban_driving",
            "--env.traffic=regular",
            "--env.episode_length=10",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    overall = json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and overall["pc_success"] == 0.0  # 2 s cannot finish a route
    # the paper's do(x) metric on driving data: the speed comes from the recorded privileged state
    capsys.readouterr()
    diagnostics.main(
        [
            f"--policy_path={checkpoint}",
            f"--dataset_root={tmp_path / 'dataset'}",
            "--repo_id=test/drive",
            "--samples=16",
            "--accel_index=1",
            "--speed_key=expert.state",
        ]
    )
    out = capsys.readouterr().out
    report = json.loads(out[out.index("{") :])
    assert 0.0 <= report["dox_flip_to_brake_fraction"] <= 1.0 and report["samples"] == 16
    assert report["probe_r2_speed_from_embedding"] <= 1.0


@pytest.mark.slow  # records, trains and evaluates with rendering
def test_metaworld_image_policy_trains_with_lerobot_train_and_evaluates_in_lerobot_eval(
    tmp_path, monkeypatch
):
    """PrimeNet on a tiny scripted push-v3 recording (frames + hand state, 2-frame history) through
    `lerobot-train`, then one short `lerobot-eval` episode in the `metaworld_small` env type."""
    pytest.importorskip("metaworld")
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.datasets.recording import expert_actor
    from lerobot_primenet.envs import MetaworldSmallEnv
    from lerobot_primenet.tasks import get_task

    env_cfg = MetaworldSmallEnv(task="push-v3", image_size=32)
    expert = get_task(env_cfg).expert(env_cfg)
    record_dataset(env_cfg, expert_actor(expert), "test/push", tmp_path / "dataset", 80, seed=0)
    monkeypatch.chdir(tmp_path)
    checkpoint = train_primenet_briefly(
        monkeypatch, tmp_path, "test/push", ["--policy.image_encoder_channels=[16,16]"]
    )
    features = json.loads((checkpoint / "config.json").read_text())["input_features"]
    assert features["observation.image"]["shape"] == [3, 32, 32] and features["observation.state"][
        "shape"
    ] == [4]
    lerobot_script(
        monkeypatch,
        "lerobot-eval",
        [
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            "--env.type=metaworld_small",
            "--env.task=push-v3",
            "--env.image_size=32",
            "--env.episode_length=10",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    overall = json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and overall["pc_success"] == 0.0  # 10 steps of 3 training steps
