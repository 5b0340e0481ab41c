"""A minimal in-process training loop for commands that train repeatedly (DAgger rounds).

It does what ``lerobot-train`` does for one policy -- LeRobot's factories, the dataset's history
windows from the policy's delta indices, the preprocessor, the policy's optimizer preset -- without the
checkpoint/logging/eval machinery, so a loop can call it many times in one process.
"""

from __future__ import annotations

from pathlib import Path

import torch
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.factory import resolve_delta_timestamps
from tqdm import tqdm

from .fast_data import InMemoryWindows


def open_training_dataset(repo_id: str, root: str | Path, policy_config) -> LeRobotDataset:
    """Open a local dataset with the history windows ``policy_config`` asks for (as lerobot-train does)."""
    meta = LeRobotDataset(repo_id, root=root).meta
    return LeRobotDataset(repo_id, root=root, delta_timestamps=resolve_delta_timestamps(policy_config, meta))


def train_policy(
    policy, preprocessor, dataset: LeRobotDataset, steps: int, batch_size: int, seed: int, optimizer=None
):
    """Run ``steps`` optimisation steps on random batches of ``dataset`` (through the in-memory fast path,
    which gives LeRobotDataset's exact windows); returns the optimizer so training can continue."""
    if optimizer is None:
        optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    generator = torch.Generator().manual_seed(seed)
    policy.train()
    for _ in tqdm(range(steps), desc="training", leave=False, mininterval=5):
        loss, _ = policy.forward(preprocessor(windows.sample(batch_size, generator)))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    policy.eval()
    return optimizer
