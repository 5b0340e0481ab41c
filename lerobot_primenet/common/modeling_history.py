"""Inference and batch handling shared by the plugin's policies.

:class:`HistoryPolicyMixin` gives a policy LeRobot's ``reset`` / ``select_action`` /
``predict_action_chunk`` with a per-episode observation history, and ``split_batch`` for training.
A method only implements ``predict(history, key) -> (B, A)`` and its ``forward`` (the loss).

Shapes (B = batch, T = n_obs_steps, K = key frames, A = action dim):
    history[feature]: (B, T, ...)   key[feature]: (B, K, ...)   predict(...) -> (B, A)
"""

from __future__ import annotations

from collections import deque

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION
from torch import Tensor, nn

from .backbones import PolicyNetwork
from .configuration_history import HistoryBCConfig
from .model_card import ModelCardMixin
from .processor_history import add_key_input, check_finite, key_input_name
from .schedulers import LOSS_MONITOR_ATTRIBUTE, LossMonitor


class NonFiniteActionError(RuntimeError):
    """The policy produced NaN or inf: raised instead of handing such an action to a robot or env."""


class HistoryPolicyMixin(ModelCardMixin):
    """Per-episode history queue and batch splitting for a ``PreTrainedPolicy`` with a HistoryBCConfig;
    the plugin's offline model card for pushes to the Hub."""

    @property
    def feature_keys(self) -> list[str]:
        return list(self.config.observation_features)

    def reset(self) -> None:
        """Clear the observation history; call at the start of every episode (lerobot-eval does)."""
        self._queues = {key: deque(maxlen=self.config.n_obs_steps) for key in self.feature_keys}

    def get_optim_params(self) -> list:
        return list(self.parameters())

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """LeRobot's training call: the method's :meth:`compute_loss`; a training step's mean loss is
        also reported to a loss-driven schedule (``plateau_decay``)."""
        loss, info = self.compute_loss(batch, reduction)
        if self.training and reduction == "mean" and torch.is_grad_enabled():
            self.loss_monitor().record(loss)
        return loss, info

    def compute_loss(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        raise NotImplementedError

    def loss_monitor(self) -> LossMonitor:
        """The policy's :class:`LossMonitor`, made on first use and attached to every parameter, where the
        optimizer's scheduler finds it."""
        monitor = self.__dict__.get("_loss_monitor")
        if monitor is None:
            monitor = self.__dict__["_loss_monitor"] = LossMonitor()
            for parameter in self.parameters():
                setattr(parameter, LOSS_MONITOR_ATTRIBUTE, monitor)
        return monitor

    def predict(self, history: dict[str, Tensor], key: dict[str, Tensor]) -> Tensor:
        raise NotImplementedError

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One frame per env in, one action per env out: (B, *feature_shape) -> (B, A).

        The queue starts filled with copies of the episode's first frame, exactly like LeRobotDataset
        pads history windows at an episode start.
        """
        return self.predict_action_chunk(batch)[:, 0]

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """Push the frame into the history queue and predict; returns (B, 1, A)."""
        for key in self.feature_keys:
            if key not in batch:
                raise KeyError(f"Input `{key}` is missing from the observation (got {sorted(batch)}).")
            expected = tuple(self.config.input_features[key].shape)
            if tuple(batch[key].shape[1:]) != expected:
                raise ValueError(
                    f"Input `{key}` has shape {tuple(batch[key].shape)} at inference; expected "
                    f"(batch, {', '.join(map(str, expected))}). Pass one frame per env; the policy keeps the history."
                )
        check_finite(batch, self.feature_keys)
        self._queues = populate_queues(self._queues, batch)
        history = {key: torch.stack(list(self._queues[key]), dim=1) for key in self.feature_keys}
        inputs = add_key_input(history, self.feature_keys, self.config.key_frame_indices)
        actions = self.predict(*self.split_batch(inputs))
        if not bool(torch.isfinite(actions).all()):
            raise NonFiniteActionError(
                f"{type(self).__name__} produced a non-finite action from finite inputs: its weights or "
                "normalisation statistics hold NaN or inf."
            )
        return actions.unsqueeze(1)

    def split_batch(self, batch: dict[str, Tensor]) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
        """Pick (history windows, key windows) out of a preprocessed batch, with clear errors."""
        history, key = {}, {}
        n_key = len(self.config.key_frame_indices)
        for name in self.feature_keys:
            if name not in batch:
                raise KeyError(f"Input `{name}` is missing from the batch (got {sorted(batch)}).")
            if key_input_name(name) not in batch:
                raise KeyError(
                    f"`{key_input_name(name)}` is missing: batches must go through the policy's preprocessor "
                    "(make_pre_post_processors), whose key-input step adds k(x)."
                )
            history[name], key[name] = batch[name], batch[key_input_name(name)]
            if history[name].shape[1] != self.config.n_obs_steps or key[name].shape[1] != n_key:
                raise ValueError(
                    f"`{name}` windows have {history[name].shape[1]} history / {key[name].shape[1]} key frames; "
                    f"the config expects n_obs_steps={self.config.n_obs_steps} and {n_key} key frame(s)."
                )
        return history, key

    def target_actions(self, batch: dict[str, Tensor]) -> Tensor:
        """The current action a_t, (B, A); with an action history (B, H, A) it is the last entry."""
        if ACTION not in batch:
            raise KeyError(f"The training batch has no `{ACTION}` (got {sorted(batch)}).")
        target = batch[ACTION]
        if target.ndim == 3:
            target = target[:, -1]
        if target.ndim != 2:
            raise ValueError(f"`action` must be (B, A) or (B, H, A), got {tuple(target.shape)}.")
        return target

    def bc_loss(self, prediction: Tensor, target: Tensor) -> Tensor:
        """Per-sample behavioral-cloning loss, (B, A) x (B, A) -> (B,)."""
        if self.config.loss == "mse":
            return F.mse_loss(prediction, target, reduction="none").mean(-1)
        return F.l1_loss(prediction, target, reduction="none").mean(-1)


def reduce_loss(per_sample: Tensor, reduction: str) -> Tensor:
    """LeRobot's forward(batch, reduction) contract: "mean" -> scalar, "none" -> (B,)."""
    if reduction == "none":
        return per_sample
    if reduction != "mean":
        raise ValueError(f"Unknown reduction {reduction!r}; choose 'mean' or 'none'.")
    return per_sample.mean()


class HistoryPolicy(HistoryPolicyMixin, PreTrainedPolicy):
    """Base of the baseline policies: validates the features, keeps the config, builds the method's
    networks (:meth:`build`) and starts with an empty history queue. Not a policy type itself."""

    config_class = HistoryBCConfig
    name = "history_policy"

    def __init__(self, config, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.build()
        self.reset()

    def build(self) -> None:
        raise NotImplementedError

    def compute_loss(self, batch, reduction: str = "mean"):
        """Plain BC loss on ``predict``; methods with extra terms override this."""
        loss = self.bc_loss(self.predict(*self.split_batch(batch)), self.target_actions(batch))
        return reduce_loss(loss, reduction), {"bc_loss": loss.detach().mean().item()}

    def history_embedding_module(self):
        """The layer whose output is the history embedding (for the copycat diagnostics' probe)."""
        return self.network.trunk[-1]

    def param_groups_with(self, module: nn.Module, **options) -> list[dict]:
        """Optimizer parameter groups: every parameter outside ``module`` (the optimizer preset's
        options), then ``module``'s own with ``options`` (e.g. lr, betas). Adam is per-parameter, so a
        group with its own options is a separate Adam inside LeRobot's single optimizer."""
        own = {id(p) for p in module.parameters()}
        rest = [p for p in self.parameters() if id(p) not in own]
        return [{"params": rest}, {"params": list(module.parameters()), **options}]

    def history_network(self, **kwargs) -> PolicyNetwork:
        return PolicyNetwork(n_frames=self.config.n_obs_steps, **self.config.backbone_kwargs(), **kwargs)

    def key_network(self, **kwargs) -> PolicyNetwork:
        return PolicyNetwork(
            n_frames=len(self.config.key_frame_indices), **self.config.backbone_kwargs(), **kwargs
        )

    def previous_and_current_actions(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """(a_{t-1}, a_t) from an action window (B, 2, A)."""
        actions = batch[ACTION]
        if actions.ndim != 3 or actions.shape[1] < 2:
            raise ValueError(
                f"{type(self).__name__} needs the previous action: `action` must be (B, 2, A) "
                f"(action_delta_indices={self.config.action_delta_indices}), got {tuple(actions.shape)}."
            )
        return actions[:, -2], actions[:, -1]
