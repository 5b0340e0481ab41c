"""End to end through LeRobot's own CLI, in fresh subprocesses: LeRobot's plugin discovery must find
`primenet` and `mujoco_pomdp` by itself -- nothing imports lerobot_primenet for it, no PYTHONPATH, no
`--*.discover_packages_path` flag, and the working directory is outside the source tree."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import make_dataset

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
