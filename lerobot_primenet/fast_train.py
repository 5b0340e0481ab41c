"""``lerobot-train`` with the in-memory fast data path, for benchmarks on small state/image datasets.

    python -m lerobot_primenet.fast_train --policy.type=primenet --dataset.repo_id=local/hopper \\
        --dataset.root=data/hopper --steps=20000 --batch_size=64 --output_dir=outputs/fast --policy.push_to_hub=false

It takes exactly ``lerobot-train``'s flags (the same ``TrainPipelineConfig``) and uses the same pieces --
``make_dataset`` (delta timestamps, ImageNet stats), ``make_policy``, ``make_pre_post_processors``,
``make_optimizer_and_scheduler`` (the policy's presets), gradient clipping, ``save_checkpoint`` -- so
its checkpoints load in ``lerobot-eval --policy.path`` (and resume in ``lerobot-train``). Only the data
loading differs: :class:`~lerobot_primenet.fast_data.InMemoryWindows` gathers a batch's windows in one
indexing operation instead of building samples one by one, in the order of an
:class:`~lerobot_primenet.fast_data.EpochSampler` (every frame once per epoch, like lerobot-train's
shuffling loader). No evaluation during training; evaluate the
checkpoint afterwards. Single process, no accelerate.

A stopped run resumes like ``lerobot-train``'s, from its last checkpoint::

    python -m lerobot_primenet.fast_train --resume=true \\
        --config_path=outputs/fast/checkpoints/last/pretrained_model/train_config.json

The checkpoint's ``training_state/`` holds, beside LeRobot's optimizer, scheduler, step and RNG states,
the batch sampler's state (its generator at the epoch's start and the position in the epoch) and the wall
time spent so far (:data:`FAST_TRAIN_STATE`), so a resumed
run draws the same batches and ends with the same weights as one that was never stopped.
"""

# No `from __future__ import annotations`: LeRobot's parser.wrap reads the real annotation type.

import csv
import json
import logging
import time
from pathlib import Path

import torch
from lerobot.common.train_utils import (
    get_step_checkpoint_dir,
    load_training_state,
    save_checkpoint,
    update_last_checkpoint,
)
from lerobot.configs import parser
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.factory import make_dataset
from lerobot.optim.factory import make_optimizer_and_scheduler
from lerobot.policies import make_policy, make_pre_post_processors
from lerobot.utils.constants import TRAINING_STATE_DIR
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.random_utils import set_seed
from safetensors.torch import load_file, save_file

from .fast_data import EpochSampler, InMemoryWindows
from .training import optimization_steps

# files fast_train adds to a checkpoint's training_state/: the batch sampler's state, and the wall time so far
FAST_TRAIN_STATE = "fast_train_state.json"
SAMPLER_RNG_STATE = "fast_train_sampler_rng.safetensors"


def train_fast(cfg: TrainPipelineConfig) -> dict:
    """Train ``cfg.policy`` on ``cfg.dataset`` for ``cfg.steps`` steps (from the checkpoint's step when
    ``cfg.resume``); returns timing and final losses. ``wall_s`` counts every segment of a resumed run."""
    process_start = time.perf_counter()
    cfg.validate()
    if cfg.env is not None:
        logging.warning("fast_train does not evaluate during training; --env is ignored.")
    set_seed(cfg.seed)
    dataset = make_dataset(cfg)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    policy = make_policy(cfg.policy, ds_meta=dataset.meta)  # a resumed run: the checkpoint's weights
    if cfg.resume:  # the checkpoint's processors (their stats) are authoritative, as in lerobot-train
        preprocessor, postprocessor = make_pre_post_processors(
            cfg.policy,
            pretrained_path=cfg.policy.pretrained_path,
            preprocessor_overrides={"device_processor": {"device": cfg.policy.device}},
        )
    else:
        preprocessor, postprocessor = make_pre_post_processors(cfg.policy, dataset_stats=dataset.meta.stats)
    optimizer, scheduler = make_optimizer_and_scheduler(cfg, policy)
    clip = cfg.optimizer.grad_clip_norm if cfg.optimizer is not None else None
    sampler = EpochSampler(len(windows), cfg.batch_size, torch.Generator().manual_seed(cfg.seed))
    cfg.output_dir.mkdir(parents=True, exist_ok=True)
    log_path = cfg.output_dir / "train_log.csv"
    done, rows, earlier_s = 0, [], 0.0
    if cfg.resume:
        done, optimizer, scheduler = load_training_state(cfg.checkpoint_path, optimizer, scheduler)
        earlier_s = load_fast_train_state(cfg.checkpoint_path / TRAINING_STATE_DIR, sampler)
        rows = [row for row in read_log(log_path) if row["step"] <= done]  # drop steps done after it
        if done >= cfg.steps:
            raise ValueError(f"Nothing to resume: the checkpoint is at step {done} of --steps={cfg.steps}.")
    start, info, step, loss = time.perf_counter(), {}, done, None
    steps = optimization_steps(
        policy, preprocessor, windows, sampler, optimizer, scheduler, clip, done + 1, cfg.steps, "fast_train"
    )
    for step, loss, info, last in steps:
        if step % cfg.log_freq == 0 or last:
            rows.append(
                {
                    "step": step,
                    "loss": loss.item(),
                    **(info or {}),
                    "time_s": earlier_s + time.perf_counter() - start,
                }
            )
            write_log(log_path, rows)
        if cfg.save_checkpoint and (step % cfg.save_freq == 0 or last):
            checkpoint_dir = get_step_checkpoint_dir(cfg.output_dir, cfg.steps, step)
            save_checkpoint(
                checkpoint_dir, step, cfg, policy, optimizer, scheduler, preprocessor, postprocessor
            )
            wall_s = earlier_s + time.perf_counter() - process_start
            save_fast_train_state(checkpoint_dir / TRAINING_STATE_DIR, sampler, wall_s)
            update_last_checkpoint(checkpoint_dir)
    seconds = time.perf_counter() - start
    return {
        "steps": step,
        "resumed_from_step": done,
        "seconds": seconds,
        "wall_s": earlier_s + time.perf_counter() - process_start,
        "samples_per_s": (step - done) * cfg.batch_size / seconds,
        "final_loss": loss.item(),
        **(info or {}),
    }


def save_fast_train_state(training_state_dir: Path, sampler: EpochSampler, wall_s: float) -> None:
    """What a checkpoint needs beyond LeRobot's training state to resume exactly: the batch sampler's
    state (LeRobot saves only the global RNGs) and the wall time spent so far."""
    save_file(sampler.state_dict(), training_state_dir / SAMPLER_RNG_STATE)
    (training_state_dir / FAST_TRAIN_STATE).write_text(json.dumps({"wall_s": wall_s}, indent=2))


def load_fast_train_state(training_state_dir: Path, sampler: EpochSampler) -> float:
    """Restore the sampler to the checkpoint's state; returns the wall time spent before it. A checkpoint
    written by ``lerobot-train`` lacks these files: resuming it here is refused rather than guessed."""
    rng_path = training_state_dir / SAMPLER_RNG_STATE
    if not rng_path.exists():
        raise FileNotFoundError(
            f"{rng_path} is missing: only checkpoints written by lerobot_primenet.fast_train resume here "
            "(resume a lerobot-train checkpoint with lerobot-train --resume=true)."
        )
    sampler.load_state_dict(load_file(rng_path))
    return resumable_wall_s(training_state_dir.parent)


def resumable_wall_s(checkpoint_dir: Path) -> float | None:
    """The wall time spent up to ``checkpoint_dir`` (a step folder) if this module can resume from it."""
    state = checkpoint_dir / TRAINING_STATE_DIR / FAST_TRAIN_STATE
    return json.loads(state.read_text())["wall_s"] if state.exists() else None


def read_log(path: Path) -> list[dict]:
    """The rows :func:`write_log` wrote (numbers back as floats, ``step`` as int; empty cells dropped)."""
    if not path.exists():
        return []
    with open(path, newline="") as log_file:
        rows = [{k: float(v) for k, v in row.items() if v != ""} for row in csv.DictReader(log_file)]
    return [{**row, "step": int(row["step"])} for row in rows]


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


def cli() -> None:
    """``primenet-train-fast``: ``lerobot-train``'s flags, with the installed policy plugins registered."""
    register_third_party_plugins()
    main()


if __name__ == "__main__":
    cli()
