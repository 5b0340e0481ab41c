"""The plugin's one training loop (:func:`optimization_steps`), run by :mod:`lerobot_primenet.fast_train`
(with checkpoints, logs and resuming) and by :func:`train_policy` for commands that train repeatedly in
one process (DAgger's passes).

A step does what ``lerobot-train`` does: a batch of the dataset's history windows (the in-memory fast
path, every frame once per epoch), the preprocessor, the policy's loss, the optimizer step after the
preset's gradient-norm clipping, the scheduler step.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import torch
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.utils.constants import OPTIMIZER_PARAM_GROUPS
from tqdm import trange

from .common.processor_history import PrimeNetObservationCheckProcessorStep
from .fast_data import EpochSampler, InMemoryWindows, PreparedBatches


def open_training_dataset(repo_id: str, root: str | Path, policy_config) -> LeRobotDataset:
    """Open a local dataset with the history windows ``policy_config`` asks for (as lerobot-train does)."""
    meta = LeRobotDataset(repo_id, root=root).meta
    return LeRobotDataset(repo_id, root=root, delta_timestamps=resolve_delta_timestamps(policy_config, meta))


def steps_for_epochs(epochs: int, frames: int, batch_size: int) -> int:
    """Gradient steps of ``epochs`` epochs over ``frames`` frames: ``epochs * ceil(frames / batch_size)``,
    the offline methods' budget rule (an epoch's last batch holds the remainder, as in lerobot-train)."""
    return epochs * math.ceil(frames / batch_size)


def optimization_steps(
    policy,
    preprocessor,
    windows: InMemoryWindows,
    sampler: EpochSampler,
    optimizer,
    scheduler,
    clip,
    first: int,
    last: int,
    desc: str = "training",
):
    """Steps ``first`` .. ``last`` of a training run; yields ``(step, loss, info, final)`` after each.

    ``clip``: the gradient-norm bound (0 or None = none). ``final`` is true at ``last`` or when a
    loss-driven schedule (plateau decay) has finished: its rate reached 0, so the run ends early."""
    use_multi_tensor_kernels(optimizer)
    batches = PreparedBatches(windows, without_redundant_checks(preprocessor), sampler)
    policy.train()
    progress = trange(first, last + 1, desc=desc, mininterval=5, initial=first - 1, total=last)
    for step in progress:
        loss, info = policy.forward(batches.next())
        optimizer.zero_grad()
        loss.backward()
        if clip:
            torch.nn.utils.clip_grad_norm_(policy.parameters(), clip)
        optimizer.step()
        if scheduler is not None:
            scheduler.step()
        final = step == last or bool(getattr(scheduler, "finished", False))
        if final or step % 1000 == 0:
            progress.set_postfix(loss=f"{loss.item():.4f}")
        yield step, loss, info, final
        if final:
            break
    policy.eval()


def use_multi_tensor_kernels(optimizer: torch.optim.Optimizer) -> None:
    """Let torch's optimizers update all parameters of a group in one multi-tensor ("foreach") call
    where the preset left the choice to torch: its CPU default is one call per parameter, which costs
    more than the update itself on the benchmarks' small networks. The arithmetic is the same (same
    weights, bit for bit). Set on every run, so a checkpoint saved before it resumes with it too."""
    for group in optimizer.param_groups:
        if group.get("foreach") is None and not group.get("fused") and "foreach" in optimizer.defaults:
            group["foreach"] = True


def match_saved_kernels(optimizer: torch.optim.Optimizer, training_state_dir: Path) -> None:
    """Give the optimizer's param groups the kernel choice (``foreach``, ``fused``) of the state saved in
    ``training_state_dir``, before LeRobot's loader reads it into them: the loader requires every saved
    value to have the type the optimizer has, and checkpoints hold torch's default (None), the
    multi-tensor choice of :func:`use_multi_tensor_kernels` or the fused kernel
    (:class:`~lerobot_primenet.common.optimizers.FusedAdamConfig`). A resumed run so keeps its kernel
    and with it its arithmetic."""
    saved_path = training_state_dir / OPTIMIZER_PARAM_GROUPS
    if not saved_path.is_file():
        return
    for group, saved in zip(optimizer.param_groups, json.loads(saved_path.read_text()), strict=False):
        for kernel in ("foreach", "fused"):
            if kernel in saved and kernel in group:
                group[kernel] = saved[kernel]


def without_redundant_checks(preprocessor):
    """The training view of a policy's preprocessor: the same steps less the plugin's non-finite
    observation check, which :class:`~lerobot_primenet.fast_data.InMemoryWindows` already made on the whole
    dataset when it loaded it (the saved preprocessor, used at evaluation, keeps it)."""
    steps = [
        s
        for s in getattr(preprocessor, "steps", [])
        if not isinstance(s, PrimeNetObservationCheckProcessorStep)
    ]
    if not hasattr(preprocessor, "steps") or len(steps) == len(preprocessor.steps):
        return preprocessor
    return replace(preprocessor, steps=steps)


def train_policy(
    policy, preprocessor, dataset: LeRobotDataset, steps: int, batch_size: int, seed: int
) -> dict:
    """Run ``steps`` optimisation steps on ``dataset``, continuing from the policy's current weights.

    As :func:`lerobot_primenet.fast_train.train_fast` does: the optimizer is the policy's preset
    (``config.get_optimizer_preset()`` over ``policy.get_optim_params()``), the learning rate follows
    the scheduler preset (``config.get_scheduler_preset()``; None = constant) built over these ``steps``,
    gradients are clipped to the optimizer preset's ``grad_clip_norm`` (0 or None = no clipping), and
    batches come from an :class:`~lerobot_primenet.fast_data.EpochSampler` seeded with ``seed`` (every
    frame once per epoch) through the in-memory fast path (LeRobotDataset's exact windows).

    The optimizer and scheduler are new on every call (no Adam moments carried over; a decaying schedule
    restarts), so each call is one self-contained pass of ``steps`` steps. Returns what the pass did:
    ``steps``, ``frames``, ``epochs`` (steps / batches per epoch), ``grad_clip_norm``, ``scheduler``
    (the preset's type or None), ``final_lr`` and ``final_loss``.
    """
    optimizer_preset = policy.config.get_optimizer_preset()
    scheduler_preset = policy.config.get_scheduler_preset()
    optimizer = optimizer_preset.build(policy.get_optim_params())
    scheduler = scheduler_preset.build(optimizer, steps) if scheduler_preset is not None and steps else None
    clip = getattr(optimizer_preset, "grad_clip_norm", None)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    sampler = EpochSampler(len(windows), batch_size, torch.Generator().manual_seed(seed))
    loss = None
    for _, step_loss, _, _ in optimization_steps(
        policy, preprocessor, windows, sampler, optimizer, scheduler, clip, 1, steps
    ):
        loss = step_loss
    return {
        "steps": steps,
        "frames": len(windows),
        "epochs": steps / sampler.batches_per_epoch(),
        "grad_clip_norm": clip or None,
        "scheduler": None if scheduler_preset is None else _preset_name(scheduler_preset),
        "final_lr": optimizer.param_groups[0]["lr"],
        "final_loss": None if loss is None else loss.item(),
    }


def _preset_name(preset) -> str:
    """A scheduler preset's registered type (``linear_decay``, ...), else its class name."""
    try:
        return preset.type
    except (AttributeError, KeyError, ValueError):
        return type(preset).__name__
