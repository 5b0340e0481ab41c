"""Learning-rate schedules of the plugin's policies, registered with LeRobot's ``LRSchedulerConfig``.

``--scheduler.type=linear_decay`` works in ``lerobot-train`` as any LeRobot scheduler does, and it is the
default preset of every plugin policy (``HistoryBCConfig.lr_schedule``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lerobot.optim.schedulers import LRSchedulerConfig
from torch.optim import Optimizer
from torch.optim.lr_scheduler import LambdaLR, LRScheduler

# Attribute a plugin policy sets on each of its parameters: the LossMonitor its forward writes the
# training loss to. A loss-driven schedule finds it through the optimizer's parameters, because
# LeRobot's train loop calls ``scheduler.step()`` with no argument.
LOSS_MONITOR_ATTRIBUTE = "_lerobot_primenet_loss_monitor"


class LossMonitor:
    """The last training loss of a policy (a detached tensor, read by the scheduler when it steps)."""

    def __init__(self) -> None:
        self.value = None

    def record(self, loss) -> None:
        self.value = loss.detach()


@LRSchedulerConfig.register_subclass("linear_decay")
@dataclass
class LinearDecaySchedulerConfig(LRSchedulerConfig):
    """The learning rate falls linearly from its initial value to 0 over the run's steps (the paper's
    MuJoCo schedule, appendix G: "use linear learning rate decay"), after an optional linear warm-up.

    Step ``s`` (0-based, the step the next update takes) uses ``lr * (1 - (s - w) / (N - w))`` for
    ``s >= w`` warm-up steps, and ``lr * (s + 1) / w`` before; ``N`` is the run's number of steps.
    """

    num_warmup_steps: int | None = 0

    def build(self, optimizer: Optimizer, num_training_steps: int) -> LambdaLR:
        warmup = int(self.num_warmup_steps or 0)
        if num_training_steps < 1 or not 0 <= warmup < num_training_steps:
            raise ValueError(
                f"linear_decay needs 0 <= num_warmup_steps < steps, got num_warmup_steps={warmup} "
                f"with steps={num_training_steps}."
            )
        return LambdaLR(optimizer, LinearDecay(warmup, num_training_steps))


@dataclass(frozen=True)
class LinearDecay:
    """The multiplier of :class:`LinearDecaySchedulerConfig` as a picklable callable."""

    warmup: int
    total: int

    def __call__(self, step: int) -> float:
        if step < self.warmup:
            return (step + 1) / self.warmup
        return max(0.0, 1.0 - (step - self.warmup) / (self.total - self.warmup))


@LRSchedulerConfig.register_subclass("plateau_decay")
@dataclass
class PlateauDecaySchedulerConfig(LRSchedulerConfig):
    """The paper's CARLA schedule (appendix C): "decay the learning rate by 0.1 whenever the loss value
    no longer decreases for 5000 gradient steps ... until the learning rate equal to 1e-7".

    The monitored value is the training loss, smoothed by an exponential moving average over about
    ``smoothing_steps`` steps; it "decreases" when it falls below the best so far by a relative
    ``threshold``. Once the learning rate would go below ``min_lr`` it is set to 0 and ``finished`` turns
    true: ``fast_train`` stops there, ``lerobot-train`` runs its remaining steps without moving the weights.
    Needs a plugin policy (it reports its loss through its parameters).
    """

    num_warmup_steps: int | None = 0
    factor: float = 0.1
    patience: int = 5000
    min_lr: float = 1e-7
    smoothing_steps: int = 500
    threshold: float = 1e-4

    def build(self, optimizer: Optimizer, num_training_steps: int) -> PlateauDecay:
        if not 0 < self.factor < 1 or self.patience < 1 or self.min_lr < 0 or self.smoothing_steps < 1:
            raise ValueError(
                "plateau_decay needs 0 < factor < 1, patience >= 1, min_lr >= 0 and smoothing_steps >= 1, got "
                f"factor={self.factor}, patience={self.patience}, min_lr={self.min_lr}, "
                f"smoothing_steps={self.smoothing_steps}."
            )
        return PlateauDecay(
            optimizer, self.factor, self.patience, self.min_lr, self.smoothing_steps, self.threshold
        )


class PlateauDecay(LRScheduler):
    """See :class:`PlateauDecaySchedulerConfig`. Its state (best loss, steps without improvement, the
    scale of every base rate) is saved with the checkpoint, so a resumed run keeps its schedule."""

    def __init__(self, optimizer, factor, patience, min_lr, smoothing_steps, threshold):
        self.factor, self.patience, self.min_lr = float(factor), int(patience), float(min_lr)
        self.alpha, self.threshold = 1.0 / int(smoothing_steps), float(threshold)
        # floats from the start (nan: no loss seen yet): LeRobot's checkpoint loader wants the saved state's
        # types to match a fresh scheduler's
        self.smoothed, self.best, self.bad_steps, self.scale, self.decays = math.nan, math.inf, 0, 1.0, 0
        self._monitor = None
        super().__init__(optimizer)

    def get_lr(self) -> list[float]:
        return [base * self.scale for base in self.base_lrs]

    @property
    def finished(self) -> bool:
        return self.scale == 0.0

    def monitor(self) -> LossMonitor | None:
        if self._monitor is None:
            params = (p for group in self.optimizer.param_groups for p in group["params"])
            self._monitor = next(
                (getattr(p, LOSS_MONITOR_ATTRIBUTE) for p in params if hasattr(p, LOSS_MONITOR_ATTRIBUTE)),
                None,
            )
        return self._monitor

    def observe(self, loss: float) -> None:
        """Account one training step's loss: decay after ``patience`` steps without improvement."""
        self.smoothed = (
            loss if math.isnan(self.smoothed) else (1 - self.alpha) * self.smoothed + self.alpha * loss
        )
        if self.smoothed < self.best * (1 - self.threshold):
            self.best, self.bad_steps = self.smoothed, 0
            return
        self.bad_steps += 1
        if self.bad_steps >= self.patience and not self.finished:
            self.bad_steps = 0
            self.decays += 1
            below = max(self.base_lrs) * self.scale * self.factor < self.min_lr
            self.scale = 0.0 if below else self.scale * self.factor

    def step(self, epoch=None) -> None:
        monitor = self.monitor() if self.last_epoch >= 0 else None
        if monitor is not None and monitor.value is not None:
            self.observe(float(monitor.value))
        super().step()

    def state_dict(self) -> dict:
        return {k: v for k, v in super().state_dict().items() if k != "_monitor"}

    def load_state_dict(self, state_dict: dict) -> None:
        super().load_state_dict({k: v for k, v in state_dict.items() if k != "_monitor"})
        self._monitor = None
