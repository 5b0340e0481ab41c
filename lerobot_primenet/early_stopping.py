"""Early stopping on the loss over held-out demonstrations, for training a policy "until it converges".

The rule (:class:`EarlyStopping`): every ``every`` steps the policy's own training objective is computed
on a held-out dataset (:func:`validation_loss`); a validation *improves* when it falls below the best so
far by more than ``min_delta`` (relative); training stops after ``patience`` validations in a row
without improvement, or at the run's ``--steps`` (the cap, over which the policy's LR schedule is built).
The policy kept is the one at the stop: at most ``patience`` validations past its best.

Validation uses the policy in eval mode (ACT then skips its VAE encoder and scores its L1 term, as its
own docstring describes validation), without gradients, and with torch's RNG forked and seeded, so a
stochastic objective (Diffusion's noise draws) is scored on the same draws every time and the training
run's random stream is not touched. A policy still fitting a first stage whose ``forward`` updates it
(VQ-BeT's VQ-VAE phase) is not validated until that stage is over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from .fast_data import InMemoryWindows


@dataclass
class EarlyStoppingConfig:
    """``fast_train --early_stopping.*`` flags; off while ``validation_root`` is None."""

    validation_root: str | None = None  # a LeRobotDataset of held-out episodes (same features)
    validation_repo_id: str = "local/validation"
    every: int = 1000  # training steps between validations
    patience: int = 5  # validations in a row without improvement before the run stops
    min_delta: float = 0.01  # relative: an improvement is a loss below best * (1 - min_delta)
    seed: int = 0  # torch seed each validation runs under

    @property
    def enabled(self) -> bool:
        return self.validation_root is not None

    def check(self) -> None:
        if self.enabled and (self.every < 1 or self.patience < 1 or not 0 <= self.min_delta < 1):
            raise ValueError(
                "early_stopping needs every >= 1, patience >= 1 and 0 <= min_delta < 1, got "
                f"every={self.every}, patience={self.patience}, min_delta={self.min_delta}."
            )


class EarlyStopping:
    """The stopping rule over a sequence of validation losses; its state resumes with a checkpoint."""

    def __init__(self, patience: int, min_delta: float):
        self.patience, self.min_delta = int(patience), float(min_delta)
        self.best, self.best_step, self.bad = math.inf, None, 0
        self.history: list[dict] = []

    def observe(self, step: int, loss: float) -> bool:
        """Account the validation at ``step``; True when training should stop here."""
        if not math.isfinite(loss):
            raise ValueError(f"The validation loss at step {step} is {loss}: training has diverged.")
        self.history.append({"step": int(step), "val_loss": float(loss)})
        if loss < self.best * (1 - self.min_delta) or self.best_step is None:
            self.best, self.best_step, self.bad = float(loss), int(step), 0
            return False
        self.bad += 1
        return self.bad >= self.patience

    @property
    def stopped(self) -> bool:
        return self.bad >= self.patience

    def state_dict(self) -> dict:
        return {"best": self.best, "best_step": self.best_step, "bad": self.bad, "history": self.history}

    def load_state_dict(self, state: dict) -> None:
        self.best, self.best_step, self.bad = state["best"], state["best_step"], state["bad"]
        self.history = list(state["history"])


def ready_for_validation(policy) -> bool:
    """False while the policy's ``forward`` still trains a first stage (VQ-BeT before its VQ-VAE is
    frozen): scoring held-out data then would fit it."""
    vqbet = getattr(policy, "vqbet", None)
    if vqbet is None:
        return True
    return bool(vqbet.action_head.vqvae_model.discretized.item())


def validation_loss(policy, preprocessor, windows: InMemoryWindows, batch_size: int, seed: int) -> float:
    """The policy's mean training objective over every window of ``windows`` (weighted by batch size)."""
    was_training = policy.training
    policy.eval()
    total, count = 0.0, 0
    with torch.no_grad(), torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for start in range(0, len(windows), batch_size):
            indices = torch.arange(start, min(start + batch_size, len(windows)))
            loss, _ = policy.forward(preprocessor(windows.batch(indices)))
            total += float(loss) * len(indices)
            count += len(indices)
    policy.train(was_training)
    return total / count
