"""The plugin's optimizer preset: LeRobot's Adam with torch's fused kernel, registered with ``OptimizerConfig``.

torch's CPU default updates Adam's parameters one tensor at a time (its multi-tensor form still computes
the bias corrections per tensor in Python); on the small networks of these benchmarks that bookkeeping
costs more than the update. The fused kernel does the whole update of a parameter group in one call.
Its arithmetic is Adam's, but not bit for bit the unfused kernels' (the weights differ by float rounding),
so a run keeps the kernel it started with when it resumes (:func:`lerobot_primenet.training.match_saved_kernels`).

``--optimizer.type=fused_adam`` works in ``lerobot-train`` as any LeRobot optimizer does, and it is the
preset of every plugin policy unless ``optimizer_fused=false`` (then LeRobot's plain ``adam``).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.optim import AdamConfig
from lerobot.optim.optimizers import OptimizerConfig


@OptimizerConfig.register_subclass("fused_adam")
@dataclass
class FusedAdamConfig(AdamConfig):
    """LeRobot's ``AdamConfig`` built with ``torch.optim.Adam(fused=True)`` (CPU, CUDA, MPS, XPU; float
    parameters). Its ``build`` passes every field to torch, ``fused`` included."""

    fused: bool = True
