"""A stopped fast_train run resumes from its last checkpoint and ends exactly where an unstopped one does,
both through ``fast_train --resume=true`` and through the sweep (which then also counts the time spent)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from primenet_test_utils import sweep_runs_in_process
from safetensors.torch import load_file

pytestmark = pytest.mark.slow  # subprocess runs of the CLIs / trainers

ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}


def fast_train(*flags: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lerobot_primenet.fast_train", *flags],
        check=True,
        env=ENV,
        cwd=cwd,
        capture_output=True,
        text=True,
    )


def weights(checkpoint: Path) -> dict:
    return load_file(checkpoint / "pretrained_model/model.safetensors")


def assert_same_weights(a: Path, b: Path) -> None:
    wa, wb = weights(a), weights(b)
    assert wa.keys() == wb.keys()
    for key in wa:
        assert (wa[key] == wb[key]).all(), key


def stop_after(checkpoints: Path, step_dir: str) -> None:
    """Make ``checkpoints`` look like a run killed after ``step_dir`` was saved: later ones gone."""
    for later in sorted(p for p in checkpoints.iterdir() if p.name > step_dir and p.name != "last"):
        shutil.rmtree(later)
    (checkpoints / "last").unlink()
    (checkpoints / "last").symlink_to(step_dir)


def test_fast_train_resumes_to_the_same_weights_and_log(tmp_path, monkeypatch):
    from conftest import make_dataset
    from primenet_test_utils import lerobot_script

    make_dataset(tmp_path / "dataset", n_episodes=2, episode_length=20)
    flags = [
        "--policy.type=history_dropout",  # draws from torch's global RNG in training, not only the sampler
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--dataset.repo_id=test/tiny",
        f"--dataset.root={tmp_path / 'dataset'}",
        "--dataset.use_imagenet_stats=false",
        "--steps=6",
        "--batch_size=8",
        "--save_freq=3",
        "--log_freq=1",
        "--wandb.enable=false",
    ]
    fast_train(*flags, f"--output_dir={tmp_path / 'straight'}", cwd=tmp_path)
    shutil.copytree(tmp_path / "straight", tmp_path / "stopped", symlinks=True)
    stop_after(tmp_path / "stopped/checkpoints", "000003")
    config = tmp_path / "stopped/checkpoints/last/pretrained_model/train_config.json"
    resumed = fast_train(
        f"--config_path={config}", "--resume=true", f"--output_dir={tmp_path / 'stopped'}", cwd=tmp_path
    )
    assert "'resumed_from_step': 3" in resumed.stdout
    assert_same_weights(tmp_path / "straight/checkpoints/000006", tmp_path / "stopped/checkpoints/000006")
    straight_log = (tmp_path / "straight/train_log.csv").read_text().splitlines()
    resumed_log = (tmp_path / "stopped/train_log.csv").read_text().splitlines()
    assert len(resumed_log) == len(straight_log) == 7  # header + one row per step, none repeated
    loss = straight_log[0].split(",").index("loss")
    assert [r.split(",")[loss] for r in resumed_log] == [r.split(",")[loss] for r in straight_log]
    state = json.loads(
        (tmp_path / "stopped/checkpoints/000006/training_state/fast_train_state.json").read_text()
    )
    assert state["wall_s"] > 0

    # a finished run has nothing to resume; a lerobot-train checkpoint (no sampler state) is refused
    finished = tmp_path / "straight/checkpoints/000006/pretrained_model/train_config.json"
    with pytest.raises(ValueError, match="Nothing to resume: the checkpoint is at step 6"):
        lerobot_script(monkeypatch, "primenet-train-fast", [f"--config_path={finished}", "--resume=true"])
    (tmp_path / "stopped/checkpoints/000003/training_state/fast_train_sampler_rng.safetensors").unlink()
    stop_after(tmp_path / "stopped/checkpoints", "000003")
    with pytest.raises(Exception, match="only checkpoints written by lerobot_primenet.fast_train"):
        lerobot_script(monkeypatch, "primenet-train-fast", [f"--config_path={config}", "--resume=true"])


def test_sweep_resumes_a_run_stopped_mid_training(tmp_path, monkeypatch):
    from lerobot_primenet.bench import run as run_module
    from lerobot_primenet.bench.config import SweepConfig

    def config(out: Path) -> Path:
        path = tmp_path / f"{out.name}.json"
        path.write_text(
            json.dumps(
                {
                    "out": str(out),
                    "seeds": [0],
                    "steps": 4,
                    "batch_size": 8,
                    "eval_episodes": 1,
                    "eval_batch_size": 1,
                    "checkpoint_every": 2,
                    "benchmarks": [
                        {
                            "name": "hopper_po",
                            "frames": 60,
                            "episode_length": 10,
                            "demonstrator": "random",
                        }
                    ],
                    "methods": [{"name": "bc", "policy_type": "bc"}],
                }
            )
        )
        return path

    sweep_runs_in_process(monkeypatch)
    straight_cfg = SweepConfig.load(config(tmp_path / "straight"))
    straight = run_module.run_one(straight_cfg, "hopper_po", "bc", 0)
    straight_run = tmp_path / "straight/runs/hopper_po/bc/seed0"
    # only the evaluated checkpoint is kept once training is done
    assert sorted(p.name for p in (straight_run / "train/checkpoints").iterdir()) == ["000004", "last"]

    # the same run, stopped after its step-2 checkpoint (the checkpoints kept as they were then)
    stopped_cfg = SweepConfig.load(config(tmp_path / "stopped"))
    stopped_run = tmp_path / "stopped/runs/hopper_po/bc/seed0"
    with monkeypatch.context() as patch:
        patch.setattr(run_module, "prune_checkpoints", lambda checkpoints: None)
        run_module.train_run(
            stopped_cfg, stopped_cfg.benchmark("hopper_po"), stopped_cfg.method("bc"), 0, stopped_run
        )
    stop_after(stopped_run / "train/checkpoints", "000002")
    resumed = run_module.run_one(stopped_cfg, "hopper_po", "bc", 0)
    assert "--- resumed from 000002" in (stopped_run / "run.log").read_text()
    assert_same_weights(straight_run / "train/checkpoints/last", stopped_run / "train/checkpoints/last")
    assert resumed["episode_returns"] == straight["episode_returns"]
    assert resumed["train_s"] > 0
    assert sorted(p.name for p in (stopped_run / "train/checkpoints").iterdir()) == ["000004", "last"]

    # a folder left by another run config is started over, not resumed
    stopped_config = json.loads((stopped_run / "config.json").read_text())
    (stopped_run / "config.json").write_text(json.dumps({**stopped_config, "seed": 1}, indent=2))
    assert run_module.resumable_checkpoint(stopped_run, json.dumps(stopped_config, indent=2)) == (None, 0.0)


@pytest.mark.parametrize("every, expected", [(0, "--save_freq=4"), (2, "--save_freq=2")])
def test_checkpoint_every_sets_the_save_frequency(tmp_path, every, expected):
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig
    from lerobot_primenet.bench.run import fast_train_command

    bench, method = Benchmark(name="b"), Method(name="bc", policy_type="bc")
    cfg = SweepConfig(benchmarks=[bench], methods=[method], steps=4, checkpoint_every=every)
    command, _ = fast_train_command(cfg, bench, method, 0, tmp_path, {}, tmp_path, steps=4)
    assert expected in command
