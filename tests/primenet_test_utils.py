"""Helpers for building a PrimeNet policy and its processors from a dataset, as lerobot-train does."""

from __future__ import annotations

import torch
from torch.utils.data import default_collate


def build_policy(dataset, **config_kwargs):
    """make_policy + make_pre_post_processors exactly as lerobot-train calls them."""
    from lerobot.policies import make_policy, make_pre_post_processors

    from lerobot_primenet import PrimeNetConfig

    config = PrimeNetConfig(device="cpu", push_to_hub=False, **config_kwargs)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    return policy, preprocessor, postprocessor


def history_dataset(dataset, n_obs_steps: int):
    """Re-open ``dataset`` with observation history, as lerobot-train does for n_obs_steps frames."""
    from lerobot.datasets import LeRobotDataset

    deltas = [i / dataset.fps for i in range(1 - n_obs_steps, 1)]
    keys = [k for k in dataset.meta.features if k.startswith("observation.")]
    return LeRobotDataset(dataset.repo_id, root=dataset.root, delta_timestamps={k: deltas for k in keys})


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
