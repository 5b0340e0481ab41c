"""End to end through LeRobot's own CLI, in fresh subprocesses: LeRobot's plugin discovery must find
`primenet` and `mujoco_pomdp` by itself -- nothing imports lerobot_primenet for it, no PYTHONPATH, no
`--*.discover_packages_path` flag, and the working directory is outside the source tree."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from conftest import make_dataset

from lerobot_primenet.policies import METHODS

pytestmark = pytest.mark.slow  # subprocess runs of the CLIs / trainers

BIN = Path(sys.executable).parent
TIMEOUT = 300


def run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "PYTHONPATH": ""}
    result = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 0, (
        f"{' '.join(cmd)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-6000:]}"
    )
    return result


ENV_ARGS = [
    "--env.type=mujoco_pomdp",
    "--env.task=Hopper-v5",
    "--env.episode_length=30",
    "--env.render_every=0",
    "--eval.n_episodes=2",
    "--eval.batch_size=2",
]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A primenet checkpoint trained by `lerobot-train` with eval during training on the env type."""
    work = tmp_path_factory.mktemp("cli")
    make_dataset(work / "dataset", n_episodes=2, episode_length=20)
    result = run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=primenet",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=test/tiny",
            f"--dataset.root={work / 'dataset'}",
            "--dataset.use_imagenet_stats=false",
            *ENV_ARGS,
            "--steps=4",
            "--batch_size=8",
            "--env_eval_freq=4",
            "--save_freq=4",
            "--log_freq=2",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={work / 'train'}",
        ],
        cwd=work,
    )
    return work, result


def test_lerobot_train_discovers_primenet_and_evaluates_during_training(trained):
    work, result = trained
    checkpoint = work / "train/checkpoints/last/pretrained_model"
    expected = {"config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json"}
    assert expected <= {p.name for p in checkpoint.iterdir()}
    assert json.loads((checkpoint / "config.json").read_text())["type"] == "primenet"
    steps = [
        s["registry_name"] for s in json.loads((checkpoint / "policy_preprocessor.json").read_text())["steps"]
    ]
    assert (
        steps.index("primenet_observation_check")
        < steps.index("normalizer_processor")
        < steps.index("primenet_key_input")
    )
    log = result.stdout + result.stderr
    assert "avg_sum_reward" in log and "'n_episodes': 2" in log  # the in-training evaluation ran


def test_lerobot_eval_runs_the_checkpoint(trained):
    work, _ = trained
    checkpoint = work / "train/checkpoints/last/pretrained_model"
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            *ENV_ARGS,
            f"--output_dir={work / 'eval'}",
        ],
        cwd=work,
    )
    info = json.loads((work / "eval/eval_info.json").read_text())
    overall = info["overall"]
    assert overall["n_episodes"] == 2
    assert overall["avg_sum_reward"] > 0


def test_plugin_is_imported_from_where_it_was_installed(tmp_path):
    """Under `make test` the package is installed with a plain (non-editable) `pip install .`."""
    result = run(
        [sys.executable, "-c", "import lerobot_primenet; print(lerobot_primenet.__file__)"], cwd=tmp_path
    )
    location = Path(result.stdout.strip())
    if os.environ.get("PRIMENET_EXPECT_INSTALLED") == "1":
        assert Path(sysconfig.get_paths()["purelib"]) in location.parents, location


POLICY_TYPES = list(METHODS)


@pytest.fixture(scope="module")
def hopper_pomdp_dataset(tmp_path_factory):
    """Demonstrations recorded in the Hopper noisy-velocity POMDP env type (random demonstrator)."""
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    root = tmp_path_factory.mktemp("pomdp") / "dataset"
    record_dataset(
        MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity", episode_length=20),
        None,
        "test/tiny",
        root,
        60,
        seed=0,
    )
    return root


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_every_method_trains_and_evaluates_on_a_hopper_pomdp_dataset_through_the_cli(
    tmp_path, hopper_pomdp_dataset, policy_type
):
    short_env = [
        "--env.type=mujoco_pomdp",
        "--env.task=Hopper-v5",
        "--env.episode_length=10",
        "--env.render_every=0",
    ]
    run(
        [
            str(BIN / "lerobot-train"),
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
        cwd=tmp_path,
    )
    checkpoint = tmp_path / "train/checkpoints/last/pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == policy_type
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            *short_env,
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    assert json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]["n_episodes"] == 1


def test_lerobot_train_runs_ddp_with_two_cpu_processes(tmp_path, hopper_pomdp_dataset):
    """LeRobot's multi-process path (accelerate's MULTI_CPU DDP, started by torchrun). On a CPU-only
    machine `accelerate launch --cpu --num_processes=2` starts a single process, so torchrun it is."""
    run(
        [
            str(BIN / "torchrun"),
            "--nproc_per_node=2",
            str(BIN / "lerobot-train"),
            "--policy.type=primenet",
            "--policy.training_mode=two_stage",
            "--policy.two_stage_priming_steps=2",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=test/tiny",
            f"--dataset.root={hopper_pomdp_dataset}",
            "--dataset.use_imagenet_stats=false",
            "--steps=4",
            "--batch_size=8",
            "--save_freq=4",
            "--env_eval_freq=0",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
        cwd=tmp_path,
    )
    state = json.loads((tmp_path / "train/checkpoints/last/training_state/training_step.json").read_text())
    assert state["num_processes"] == 2 and state["step"] == 4


def test_driving_image_policy_trains_with_lerobot_train_and_drives_in_lerobot_eval(tmp_path):
    """PrimeNet with the small-CNN image backbone on a tiny recorded driving dataset (7-frame history
    of grayscale frames), then one short `lerobot-eval` episode in the `urban_driving` env type."""
    pytest.importorskip("highway_env")
    from primenet_test_utils import record_driving

    record_driving(
        tmp_path / "dataset",
        "test/drive",
        80,
        episode_length=40,
        action_noise_std=0.4,
        action_noise_fraction=0.1,
    )
    run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=primenet",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.n_obs_steps=7",
            "--policy.image_backbone=small_cnn",
            "--dataset.repo_id=test/drive",
            f"--dataset.root={tmp_path / 'dataset'}",
            "--dataset.use_imagenet_stats=false",
            "--steps=3",
            "--batch_size=4",
            "--save_freq=3",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
        cwd=tmp_path,
    )
    checkpoint = tmp_path / "train/checkpoints/last/pretrained_model"
    config = json.loads((checkpoint / "config.json").read_text())
    assert config["input_features"]["observation.images.top"]["shape"] == [1, 64, 128]
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            "--env.type=urban_driving",
            "--env.traffic=regular",
            "--env.episode_length=10",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    overall = json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and overall["pc_success"] == 0.0  # 2 s cannot finish a route
    # the paper's do(x) metric on driving data: the speed comes from the recorded privileged state
    result = run(
        [
            sys.executable,
            "-m",
            "lerobot_primenet.diagnostics",
            f"--policy_path={checkpoint}",
            f"--dataset_root={tmp_path / 'dataset'}",
            "--repo_id=test/drive",
            "--samples=16",
            "--accel_index=1",
            "--speed_key=expert.state",
        ],
        cwd=tmp_path,
    )
    report = json.loads(result.stdout[result.stdout.index("{") :])
    assert 0.0 <= report["dox_flip_to_brake_fraction"] <= 1.0 and report["samples"] == 16
