"""``lerobot-train`` with the in-memory fast data path, for benchmarks on small state/image datasets.

    python -m lerobot_primenet.fast_train --policy.type=primenet --dataset.repo_id=local/hopper \\
        --dataset.root=data/hopper --steps=20000 --batch_size=64 --output_dir=outputs/fast --policy.push_to_hub=false

It takes ``lerobot-train``'s flags (a ``TrainPipelineConfig`` subclass, :class:`FastTrainConfig`, which
adds ``--early_stopping.*``) and uses the same pieces --
``make_dataset`` (delta timestamps, ImageNet stats), ``make_policy``, ``make_pre_post_processors``,
``make_optimizer_and_scheduler`` (the policy's presets), gradient clipping, ``save_checkpoint`` -- so
its checkpoints load in ``lerobot-eval --policy.path`` (and resume in ``lerobot-train``). Only the data
loading differs: :class:`~lerobot_primenet.fast_data.InMemoryWindows` gathers a batch's windows in one
indexing operation instead of building samples one by one, in the order of an
:class:`~lerobot_primenet.fast_data.EpochSampler` (every frame once per epoch, like lerobot-train's
shuffling loader). No evaluation in an env during training (evaluate the checkpoints afterwards); with
``--early_stopping.validation_root`` the loss on held-out demonstrations is tracked and training stops
when it no longer improves (:mod:`lerobot_primenet.early_stopping`). Single process, no accelerate.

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
from dataclasses import dataclass, field
from pathlib import Path

import draccus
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

from .early_stopping import EarlyStopping, EarlyStoppingConfig, ready_for_validation, validation_loss
from .fast_data import EpochSampler, InMemoryWindows
from .training import match_saved_kernels, open_training_dataset, optimization_steps

# files fast_train adds to a checkpoint's training_state/: the batch sampler's state, and the wall time so far
FAST_TRAIN_STATE = "fast_train_state.json"
SAMPLER_RNG_STATE = "fast_train_sampler_rng.safetensors"


@dataclass
class FastTrainConfig(TrainPipelineConfig):
    """``lerobot-train``'s config plus ``--early_stopping.*`` (see :mod:`lerobot_primenet.early_stopping`):
    with a held-out dataset, training stops once its loss no longer improves; ``--steps`` is the cap.

    A checkpoint's ``train_config.json`` holds ``lerobot-train``'s fields only (so it loads as a
    ``TrainPipelineConfig``, for ``lerobot-train`` and the hub tools); the early-stopping settings and
    the rule's state go to its ``training_state/`` with the sampler's, and a resumed run reads them there.
    """

    early_stopping: EarlyStoppingConfig = field(default_factory=EarlyStoppingConfig)

    def _save_pretrained(self, save_directory: Path) -> None:
        from lerobot.configs.train import TRAIN_CONFIG_NAME

        encoded = draccus.encode(self)
        encoded.pop("early_stopping")
        (save_directory / TRAIN_CONFIG_NAME).write_text(json.dumps(encoded, indent=4))


def train_fast(cfg: FastTrainConfig) -> dict:
    """Train ``cfg.policy`` on ``cfg.dataset`` for ``cfg.steps`` steps (from the checkpoint's step when
    ``cfg.resume``), or until early stopping stops it; returns timing and final losses. ``wall_s`` counts
    every segment of a resumed run."""
    process_start = time.perf_counter()
    cfg.validate()
    early = getattr(cfg, "early_stopping", None) or EarlyStoppingConfig()  # a TrainPipelineConfig: off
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
    stopping = EarlyStopping(early.patience, early.min_delta)
    if cfg.resume:
        match_saved_kernels(optimizer, cfg.checkpoint_path / TRAINING_STATE_DIR)
        done, optimizer, scheduler = load_training_state(cfg.checkpoint_path, optimizer, scheduler)
        earlier_s, saved_stopping = load_fast_train_state(cfg.checkpoint_path / TRAINING_STATE_DIR, sampler)
        if saved_stopping is not None:
            early = draccus.decode(EarlyStoppingConfig, saved_stopping["config"])
            stopping = EarlyStopping(early.patience, early.min_delta)
            stopping.load_state_dict(saved_stopping["state"])
        rows = [row for row in read_log(log_path) if row["step"] <= done]  # drop steps done after it
        if done >= cfg.steps:
            raise ValueError(f"Nothing to resume: the checkpoint is at step {done} of --steps={cfg.steps}.")
        if stopping.stopped:
            raise ValueError(f"Nothing to resume: early stopping ended this run at step {done}.")
    early.check()
    held_out = None
    if early.enabled:
        held_out = InMemoryWindows(
            open_training_dataset(early.validation_repo_id, early.validation_root, cfg.policy),
            dataset.delta_timestamps,
        )
    start, info, step, loss = time.perf_counter(), {}, done, None
    steps = optimization_steps(
        policy, preprocessor, windows, sampler, optimizer, scheduler, clip, done + 1, cfg.steps, "fast_train"
    )
    for step, loss, info, last in steps:
        validated = {}
        if held_out is not None and step % early.every == 0 and ready_for_validation(policy):
            validated["val_loss"] = validation_loss(
                policy, preprocessor, held_out, cfg.batch_size, early.seed
            )
            last = stopping.observe(step, validated["val_loss"]) or last
        if step % cfg.log_freq == 0 or last or validated:
            rows.append(
                {
                    "step": step,
                    "loss": loss.item(),
                    **(info or {}),
                    **validated,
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
            save_fast_train_state(
                checkpoint_dir / TRAINING_STATE_DIR,
                sampler,
                wall_s,
                (early, stopping) if early.enabled else None,
            )
            update_last_checkpoint(checkpoint_dir)
        if last:
            break
    seconds = time.perf_counter() - start
    return {
        "steps": step,
        "resumed_from_step": done,
        "seconds": seconds,
        "wall_s": earlier_s + time.perf_counter() - process_start,
        "samples_per_s": (step - done) * cfg.batch_size / seconds,
        "final_loss": loss.item(),
        **(info or {}),
        **(
            {
                "stopped_early": stopping.stopped,
                "best_step": stopping.best_step,
                "best_val_loss": stopping.best,
            }
            if early.enabled
            else {}
        ),
    }


def save_fast_train_state(
    training_state_dir: Path,
    sampler: EpochSampler,
    wall_s: float,
    early_stopping: tuple[EarlyStoppingConfig, EarlyStopping] | None = None,
) -> None:
    """What a checkpoint needs beyond LeRobot's training state to resume exactly: the batch sampler's
    state (LeRobot saves only the global RNGs), the wall time spent so far, and early stopping's settings
    and state when it is on."""
    save_file(sampler.state_dict(), training_state_dir / SAMPLER_RNG_STATE)
    state: dict = {"wall_s": wall_s}
    if early_stopping is not None:
        config, rule = early_stopping
        state["early_stopping"] = {"config": draccus.encode(config), "state": rule.state_dict()}
    (training_state_dir / FAST_TRAIN_STATE).write_text(json.dumps(state, indent=2))


def load_fast_train_state(training_state_dir: Path, sampler: EpochSampler) -> tuple[float, dict | None]:
    """Restore the sampler to the checkpoint's state; returns the wall time spent before it and early
    stopping's saved settings and state (None when it was off). A checkpoint written by ``lerobot-train``
    lacks these files: resuming it here is refused rather than guessed."""
    rng_path = training_state_dir / SAMPLER_RNG_STATE
    if not rng_path.exists():
        raise FileNotFoundError(
            f"{rng_path} is missing: only checkpoints written by lerobot_primenet.fast_train resume here "
            "(resume a lerobot-train checkpoint with lerobot-train --resume=true)."
        )
    sampler.load_state_dict(load_file(rng_path))
    state = json.loads((training_state_dir / FAST_TRAIN_STATE).read_text())
    return state["wall_s"], state.get("early_stopping")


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
def main(cfg: FastTrainConfig) -> dict:
    result = train_fast(cfg)
    print(result)
    return result


def cli() -> None:
    """``primenet-train-fast``: ``lerobot-train``'s flags, with the installed policy plugins registered."""
    register_third_party_plugins()
    main()


if __name__ == "__main__":
    cli()
