"""``lerobot-train`` with the in-memory fast data path, for benchmarks on small state/image datasets.

    python -m lerobot_primenet.fast_train --policy.type=primenet --dataset.repo_id=local/hopper \\
        --dataset.root=data/hopper --steps=20000 --batch_size=64 --output_dir=outputs/fast --policy.push_to_hub=false

It takes exactly ``lerobot-train``'s flags (the same ``TrainPipelineConfig``) and uses the same pieces --
``make_dataset`` (delta timestamps, ImageNet stats), ``make_policy``, ``make_pre_post_processors``,
``make_optimizer_and_scheduler`` (the policy's presets), gradient clipping, ``save_checkpoint`` -- so
its checkpoints load in ``lerobot-eval --policy.path`` (and resume in ``lerobot-train``). Only the data
loading differs: :class:`~lerobot_primenet.fast_data.InMemoryWindows` gathers a batch's windows in one
indexing operation instead of building samples one by one. No evaluation during training; evaluate the
checkpoint afterwards. Single process, no accelerate.
"""

# No `from __future__ import annotations`: LeRobot's parser.wrap reads the real annotation type.

import csv
import logging
import time
from pathlib import Path

import torch
from lerobot.common.train_utils import get_step_checkpoint_dir, save_checkpoint, update_last_checkpoint
from lerobot.configs import parser
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.factory import make_dataset
from lerobot.optim.factory import make_optimizer_and_scheduler
from lerobot.policies import make_policy, make_pre_post_processors
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.random_utils import set_seed
from tqdm import trange

from .fast_data import InMemoryWindows


def train_fast(cfg: TrainPipelineConfig) -> dict:
    """Train ``cfg.policy`` on ``cfg.dataset`` for ``cfg.steps`` steps; returns timing and final losses."""
    cfg.validate()
    if cfg.env is not None:
        logging.warning("fast_train does not evaluate during training; --env is ignored.")
    set_seed(cfg.seed)
    dataset = make_dataset(cfg)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    policy = make_policy(cfg.policy, ds_meta=dataset.meta)
    preprocessor, postprocessor = make_pre_post_processors(cfg.policy, dataset_stats=dataset.meta.stats)
    optimizer, scheduler = make_optimizer_and_scheduler(cfg, policy)
    clip = cfg.optimizer.grad_clip_norm if cfg.optimizer is not None else None
    generator = torch.Generator().manual_seed(cfg.seed)
    cfg.output_dir.mkdir(parents=True, exist_ok=True)
    log_path = cfg.output_dir / "train_log.csv"
    policy.train()
    start, info = time.perf_counter(), {}
    rows: list[dict] = []
    progress = trange(1, cfg.steps + 1, desc="fast_train", mininterval=5)
    for step in progress:
        batch = preprocessor(windows.sample(cfg.batch_size, generator))
        loss, info = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        if clip:
            torch.nn.utils.clip_grad_norm_(policy.parameters(), clip)
        optimizer.step()
        if scheduler is not None:
            scheduler.step()
        if step % cfg.log_freq == 0 or step == cfg.steps:
            rows.append(
                {"step": step, "loss": loss.item(), **(info or {}), "time_s": time.perf_counter() - start}
            )
            write_log(log_path, rows)
            progress.set_postfix(loss=f"{loss.item():.4f}")
        if cfg.save_checkpoint and (step % cfg.save_freq == 0 or step == cfg.steps):
            checkpoint_dir = get_step_checkpoint_dir(cfg.output_dir, cfg.steps, step)
            save_checkpoint(
                checkpoint_dir, step, cfg, policy, optimizer, scheduler, preprocessor, postprocessor
            )
            update_last_checkpoint(checkpoint_dir)
    seconds = time.perf_counter() - start
    return {
        "steps": cfg.steps,
        "seconds": seconds,
        "samples_per_s": cfg.steps * cfg.batch_size / seconds,
        "final_loss": loss.item(),
        **(info or {}),
    }


def write_log(path: Path, rows: list[dict]) -> None:
    """The training log as CSV, rewritten at each log step (a few dozen rows): a policy's loss terms can
    change during training (VQ-BeT reports its VQ-VAE's, then its GPT's), so the columns are the union
    of every row's keys and a row leaves the others empty."""
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with open(path, "w", newline="") as log_file:
        writer = csv.DictWriter(log_file, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


@parser.wrap()
def main(cfg: TrainPipelineConfig) -> dict:
    result = train_fast(cfg)
    print(result)
    return result


if __name__ == "__main__":
    register_third_party_plugins()
    main()
