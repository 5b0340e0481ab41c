"""Early stopping on held-out demonstrations: the rule stops on a flat validation curve and not on a falling
one; validating does not change the training run; a stopped run's checkpoint is lerobot-train's format and
a resumed run keeps the rule's state."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import torch

from lerobot_primenet.early_stopping import EarlyStopping, EarlyStoppingConfig


def test_a_flat_validation_curve_stops_after_patience_validations():
    rule = EarlyStopping(patience=3, min_delta=0.01)
    losses = [1.0, 0.8, 0.799, 0.8, 0.801]  # 0.799 is not 1% below 0.8
    assert [rule.observe(100 * (i + 1), loss) for i, loss in enumerate(losses)] == [
        False,
        False,
        False,
        False,
        True,
    ]
    assert rule.best_step == 200 and rule.best == 0.8 and rule.stopped


def test_a_falling_validation_curve_never_stops():
    rule = EarlyStopping(patience=2, min_delta=0.01)
    assert not any(rule.observe(step, 0.9**step) for step in range(1, 60))
    assert rule.best_step == 59 and not rule.stopped


def test_a_slow_but_steady_fall_counts_only_against_the_best_so_far():
    rule = EarlyStopping(patience=2, min_delta=0.1)
    # each step is 6% below the last, so two steps are ~12% below the best: improvement every other one
    assert not any(rule.observe(step, 0.94**step) for step in range(1, 40))


def test_the_rule_resumes_from_its_state_and_refuses_a_diverged_loss():
    rule = EarlyStopping(patience=2, min_delta=0.0)
    rule.observe(1, 1.0)
    rule.observe(2, 1.5)
    resumed = EarlyStopping(patience=2, min_delta=0.0)
    resumed.load_state_dict(json.loads(json.dumps(rule.state_dict())))
    assert resumed.observe(3, 1.2) and resumed.history[-1] == {"step": 3, "val_loss": 1.2}
    with pytest.raises(ValueError, match="step 4 is nan"):
        resumed.observe(4, math.nan)
    with pytest.raises(ValueError, match="patience >= 1"):
        EarlyStoppingConfig(validation_root="x", patience=0).check()


def _config(tmp_path, name, steps, early_stopping=None):
    from lerobot.configs.default import DatasetConfig, WandBConfig
    from lerobot.policies import make_policy_config

    from lerobot_primenet.fast_train import FastTrainConfig

    return FastTrainConfig(
        dataset=DatasetConfig(repo_id="test/tiny", root=str(tmp_path / "train_data")),
        # history dropout draws from torch's global RNG while training
        policy=make_policy_config("history_dropout", device="cpu", push_to_hub=False),
        output_dir=tmp_path / name,
        steps=steps,
        batch_size=8,
        save_freq=4,
        log_freq=1,
        seed=0,
        wandb=WandBConfig(enable=False),
        early_stopping=early_stopping or EarlyStoppingConfig(),
    )


def _losses(run_dir) -> list[float]:
    from lerobot_primenet.fast_train import read_log

    return [row["loss"] for row in read_log(run_dir / "train_log.csv")]


def test_fast_train_stops_on_the_held_out_loss_without_changing_the_training_run(tmp_path):
    from conftest import make_dataset
    from lerobot.configs.train import TrainPipelineConfig

    from lerobot_primenet.fast_train import read_log, train_fast

    make_dataset(tmp_path / "train_data", n_episodes=2, episode_length=20)
    make_dataset(tmp_path / "held_out", n_episodes=1, episode_length=20, seed=1)
    # min_delta 0.9: no validation after the first improves enough, so the run stops at 2 * (1 + 2)
    early = EarlyStoppingConfig(
        validation_root=str(tmp_path / "held_out"), every=2, patience=2, min_delta=0.9
    )
    stopped = train_fast(_config(tmp_path, "stopped", 20, early))
    plain = train_fast(_config(tmp_path, "plain", 20))
    assert stopped["steps"] == 6 and stopped["stopped_early"] and stopped["best_step"] == 2
    assert _losses(tmp_path / "stopped") == _losses(tmp_path / "plain")[:6]
    validated = [row for row in read_log(tmp_path / "stopped/train_log.csv") if "val_loss" in row]
    assert [row["step"] for row in validated] == [2, 4, 6] and plain["steps"] == 20
    last = tmp_path / "stopped/checkpoints/last"
    assert last.resolve().name == "000006"
    # the checkpoint's train config is lerobot-train's; the rule's settings and state sit beside the sampler's
    assert TrainPipelineConfig.from_pretrained(last / "pretrained_model").steps == 20
    state = json.loads((last / "training_state/fast_train_state.json").read_text())
    assert state["early_stopping"]["config"]["patience"] == 2
    assert [h["step"] for h in state["early_stopping"]["state"]["history"]] == [2, 4, 6]


def test_validation_leaves_the_random_stream_and_the_mode_as_they_were(state_dataset):
    from lerobot.datasets.factory import resolve_delta_timestamps
    from primenet_test_utils import build_policy

    from lerobot_primenet.early_stopping import validation_loss
    from lerobot_primenet.fast_data import InMemoryWindows

    policy, preprocessor, _ = build_policy(state_dataset, "history_dropout")
    windows = InMemoryWindows(state_dataset, resolve_delta_timestamps(policy.config, state_dataset.meta))
    policy.train()
    before = torch.random.get_rng_state()
    first = validation_loss(policy, preprocessor, windows, 16, seed=3)
    assert torch.equal(torch.random.get_rng_state(), before) and policy.training
    assert validation_loss(policy, preprocessor, windows, 16, seed=3) == first
    assert math.isfinite(first)


@pytest.mark.slow
def test_a_resumed_run_keeps_the_rules_state(tmp_path, monkeypatch):
    """Trained in this process, resumed in a fresh one (which has only the checkpoint to go on)."""
    from conftest import make_dataset
    from primenet_test_utils import lerobot_script

    make_dataset(tmp_path / "train_data", n_episodes=2, episode_length=20)
    make_dataset(tmp_path / "held_out", n_episodes=1, episode_length=20, seed=1)
    flags = [
        "--policy.type=history_dropout",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--dataset.repo_id=test/tiny",
        f"--dataset.root={tmp_path / 'train_data'}",
        "--steps=20",
        "--batch_size=8",
        "--save_freq=4",
        "--log_freq=1",
        "--wandb.enable=false",
        f"--early_stopping.validation_root={tmp_path / 'held_out'}",
        "--early_stopping.every=2",
        "--early_stopping.patience=3",
        "--early_stopping.min_delta=0.9",
        f"--output_dir={tmp_path / 'run'}",
    ]
    env = {"HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "PATH": ""}
    command = [sys.executable, "-m", "lerobot_primenet.fast_train"]
    monkeypatch.chdir(tmp_path)
    lerobot_script(monkeypatch, "primenet-train-fast", flags)
    # stopped at 8 (validations at 2, 4, 6, 8; best at 2): resume from the checkpoint at 4
    checkpoints = tmp_path / "run/checkpoints"
    assert (checkpoints / "last").resolve().name == "000008"
    (checkpoints / "last").unlink()
    (checkpoints / "last").symlink_to("000004")
    config = checkpoints / "000004/pretrained_model/train_config.json"
    resumed = subprocess.run(
        [*command, f"--config_path={config}", "--resume=true", f"--output_dir={tmp_path / 'run'}"],
        check=True,
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert "'steps': 8" in resumed.stdout and "'best_step': 2" in resumed.stdout
