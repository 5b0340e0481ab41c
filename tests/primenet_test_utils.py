"""Helpers for building a PrimeNet policy and its processors from a dataset, as lerobot-train does."""

from __future__ import annotations

import logging
import subprocess
import sys
import threading
import traceback

import torch
from torch.utils.data import default_collate


def build_policy(dataset, policy_type: str = "primenet", **config_kwargs):
    """make_policy + make_pre_post_processors exactly as lerobot-train calls them."""
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    import lerobot_primenet  # noqa: F401  (registers the plugin's types in this process)

    config = make_policy_config(policy_type, device="cpu", push_to_hub=False, **config_kwargs)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    return policy, preprocessor, postprocessor


def history_dataset(dataset, config):
    """Re-open ``dataset`` with the history a policy config asks for, as lerobot-train does.

    ``config`` may also be an int: the number of observation frames, with no action history.
    """
    from lerobot.datasets import LeRobotDataset
    from lerobot.datasets.factory import resolve_delta_timestamps

    if isinstance(config, int):
        deltas = [i / dataset.fps for i in range(1 - config, 1)]
        timestamps = {k: deltas for k in dataset.meta.features if k.startswith("observation.")}
    else:
        timestamps = resolve_delta_timestamps(config, dataset.meta)
    return LeRobotDataset(dataset.repo_id, root=dataset.root, delta_timestamps=timestamps)


def training_batch(dataset, indices, preprocessor):
    """Collate dataset items into a batch and run the preprocessor on it."""
    return preprocessor(default_collate([dataset[int(i)] for i in indices]))


def train_steps(policy, batch, steps: int = 1, lr: float = 1e-3) -> list[float]:
    policy.train()
    optimizer = torch.optim.Adam(policy.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses


def fast_train_in_process(repo_id: str, root, policy_config, output_dir, steps: int, batch_size: int) -> dict:
    """``lerobot_primenet.fast_train`` in this process on a local dataset, one checkpoint at the end;
    returns its result (the checkpoint is ``output_dir/checkpoints/last/pretrained_model``)."""
    from lerobot.configs.default import DatasetConfig, WandBConfig
    from lerobot.configs.train import TrainPipelineConfig

    from lerobot_primenet.fast_train import train_fast

    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id=repo_id, root=str(root)),
        policy=policy_config,
        output_dir=output_dir,
        steps=steps,
        batch_size=batch_size,
        save_freq=steps,
        log_freq=max(1, steps // 2),
        wandb=WandBConfig(enable=False),
    )
    return train_fast(cfg)


def record_driving(root, repo_id: str, frames: int, episode_length: int, **noise):
    """A small driving recording by the rule-based expert (mixed traffic), as the benchmarks record it."""
    from lerobot_primenet.datasets import expert_actor, record_dataset
    from lerobot_primenet.envs import UrbanDrivingEnv
    from lerobot_primenet.experts.driving import DrivingExpert

    env_cfg = UrbanDrivingEnv(traffic="mixed", episode_length=episode_length)
    return record_dataset(env_cfg, expert_actor(DrivingExpert()), repo_id, root, frames, seed=0, **noise)


def lerobot_script(monkeypatch, name: str, args: list[str]) -> None:
    """The console script ``name`` (lerobot-train, lerobot-eval or primenet-train-fast) on the command line
    ``args``, in this process. LeRobot's logging set-up replaces the root logger's handlers; they are put
    back afterwards."""
    from lerobot.scripts import lerobot_eval, lerobot_train

    from lerobot_primenet import fast_train

    entry = {
        "lerobot-train": lerobot_train.main,
        "lerobot-eval": lerobot_eval.main,
        "primenet-train-fast": fast_train.cli,
    }[name]
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    monkeypatch.setattr(sys, "argv", [name, *args])
    try:
        entry()
    finally:
        root.handlers[:] = handlers
        root.setLevel(level)


def sweep_runs_in_process(monkeypatch) -> None:
    """The commands a sweep starts (one run: ``bench.sweep --benchmark=...``; its trainer: ``fast_train``,
    ``dagger``) run in this process from their own command lines, one at a time, instead of in fresh
    Python processes: what the test checks is the same, without a torch import per command. Any other
    command still runs as a subprocess."""
    from lerobot_primenet import dagger
    from lerobot_primenet.bench import sweep

    modules = {
        "lerobot_primenet.bench.sweep": sweep.main,
        "lerobot_primenet.fast_train": lambda args: lerobot_script(monkeypatch, "primenet-train-fast", args),
        "lerobot_primenet.dagger": dagger.main,
    }
    real_run, one_at_a_time = subprocess.run, threading.RLock()

    def run_here(command, check=False, **kwargs):
        if command[1:2] != ["-m"] or command[2] not in modules:
            return real_run(command, check=check, **kwargs)
        with one_at_a_time:
            try:
                modules[command[2]](command[3:])
            except Exception:
                if check:
                    raise subprocess.CalledProcessError(1, command, stderr=traceback.format_exc()) from None
                return subprocess.CompletedProcess(command, 1, "", traceback.format_exc())
        return subprocess.CompletedProcess(command, 0, "", "")

    monkeypatch.setattr(subprocess, "run", run_here)
