"""Baseline policies, one class per method, all on the plugin's shared backbones and history queue.

Each class implements ``predict(history, key) -> (B, A)`` (used at inference through the shared queue)
and ``forward(batch)`` (its training loss). Shapes as in :mod:`lerobot_primenet.common.modeling_history`;
methods that need past actions get ``batch["action"]`` as (B, H, A), oldest first, current last.
Which paper each implements and the choices it leaves open are documented on the config classes in
:mod:`lerobot_primenet.configuration_baselines`.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from torch import Tensor

from .common.backbones import PolicyNetwork, make_mlp
from .common.kernels import hscic
from .common.modeling_history import HistoryPolicyMixin, reduce_loss
from .configuration_baselines import (
    AverageEnsembleConfig,
    BCConfig,
    FCAConfig,
    HistoryDropoutConfig,
    KeyFrameConfig,
    PALRConfig,
    RAPConfig,
)


class _BaselinePolicy(HistoryPolicyMixin, PreTrainedPolicy):
    """Common constructor: validate features, keep the config, start with an empty history queue."""

    config_class = BCConfig
    name = "_baseline"

    def __init__(self, config, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.build()
        self.reset()

    def build(self) -> None:
        raise NotImplementedError

    def forward(self, batch, reduction: str = "mean"):
        """Plain BC loss on ``predict``; methods with extra terms override this."""
        loss = self.bc_loss(self.predict(*self.split_batch(batch)), self.target_actions(batch))
        return reduce_loss(loss, reduction), {"bc_loss": loss.mean().item()}

    def history_embedding_module(self):
        """The layer whose output is the history embedding (for the copycat diagnostics' probe)."""
        return self.network.trunk[-1]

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


class BCPolicy(_BaselinePolicy):
    """Behavioral cloning: one PolicyNetwork on the history (BC-OH) or the key input (BC-SO)."""

    config_class = BCConfig
    name = "bc"

    def build(self) -> None:
        self.network = (
            self.history_network() if self.config.observation_input == "history" else self.key_network()
        )

    def predict(self, history, key):
        return self.network(history if self.config.observation_input == "history" else key)[0]


class AverageEnsemblePolicy(_BaselinePolicy):
    """Mean of a BC-OH and a BC-SO network's actions; each trained with its own BC loss."""

    config_class = AverageEnsembleConfig
    name = "average_ensemble"

    def build(self) -> None:
        self.history_member = self.history_network()
        self.key_member = self.key_network()

    def predict(self, history, key):
        return 0.5 * (self.history_member(history)[0] + self.key_member(key)[0])

    def history_embedding_module(self):
        return self.history_member.trunk[-1]

    def forward(self, batch, reduction: str = "mean"):
        history, key = self.split_batch(batch)
        target = self.target_actions(batch)
        history_loss = self.bc_loss(self.history_member(history)[0], target)
        key_loss = self.bc_loss(self.key_member(key)[0], target)
        info = {"history_member_loss": history_loss.mean().item(), "key_member_loss": key_loss.mean().item()}
        return reduce_loss(history_loss + key_loss, reduction), info


class HistoryDropoutPolicy(_BaselinePolicy):
    """BC-OH with dropout on the frames that are not the key input, in training mode only."""

    config_class = HistoryDropoutConfig
    name = "history_dropout"

    def build(self) -> None:
        self.network = self.history_network()
        key = set(self.config.key_frame_indices)
        self.past_frames = [i for i in range(self.config.n_obs_steps) if i not in key]

    def drop_history(self, history: dict[str, Tensor]) -> dict[str, Tensor]:
        p = self.config.history_dropout_p
        if not self.training or p == 0 or not self.past_frames:
            return history
        out = {}
        for name, window in history.items():
            past = window[:, self.past_frames]
            if past.ndim == 5:  # images (B, T', C, H, W): erase whole channels
                past = F.dropout2d(past.flatten(1, 2), p, training=True).view_as(past)
            else:
                past = F.dropout(past, p, training=True)
            window = window.clone()
            window[:, self.past_frames] = past
            out[name] = window
        return out

    def predict(self, history, key):
        return self.network(self.drop_history(history))[0]


class KeyFramePolicy(_BaselinePolicy):
    """BC-OH whose loss up-weights the samples the action-prediction module predicts worst."""

    config_class = KeyFrameConfig
    name = "keyframe"

    def build(self) -> None:
        cfg = self.config
        self.network = self.history_network()
        self.apm = make_mlp(cfg.apm_num_actions * cfg.action_dim, tuple(cfg.apm_hidden_dims), cfg.action_dim)

    def predict(self, history, key):
        return self.network(history)[0]

    def apm_error(self, batch: dict[str, Tensor]) -> Tensor:
        """Per-sample squared error of the APM's prediction of a_t from the previous actions, (B,)."""
        actions = batch[ACTION]
        expected = self.config.apm_num_actions + 1
        if actions.ndim != 3 or actions.shape[1] != expected:
            raise ValueError(f"KeyFrame needs `action` as (B, {expected}, A), got {tuple(actions.shape)}.")
        prediction = self.apm(actions[:, :-1].flatten(1))
        return F.mse_loss(prediction, actions[:, -1], reduction="none").mean(-1)

    def keyframe_weights(self, apm_error: Tensor) -> Tensor:
        """Weight `keyframe_weight` for the top `keyframe_top_fraction` APM errors of the batch, else 1."""
        count = max(1, math.ceil(self.config.keyframe_top_fraction * apm_error.shape[0]))
        weights = torch.ones_like(apm_error)
        weights[torch.topk(apm_error.detach(), count).indices] = self.config.keyframe_weight
        return weights

    def forward(self, batch, reduction: str = "mean"):
        target = self.target_actions(batch)
        apm_error = self.apm_error(batch)
        weights = self.keyframe_weights(apm_error)
        bc = self.bc_loss(self.predict(*self.split_batch(batch)), target)
        info = {"bc_loss": bc.mean().item(), "apm_loss": apm_error.mean().item()}
        return reduce_loss(weights * bc + apm_error, reduction), info


class _GradientReversal(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: Tensor, scale: float) -> Tensor:
        ctx.scale = scale
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad: Tensor):
        return -ctx.scale * grad, None


class FCAPolicy(_BaselinePolicy):
    """BC-OH whose history embedding is trained, through gradient reversal, to hide a_{t-1} from an
    adversary that sees the embedding and a_t."""

    config_class = FCAConfig
    name = "fca"

    def build(self) -> None:
        cfg = self.config
        self.network = self.history_network()
        self.adversary = make_mlp(
            cfg.hidden_dims[-1] + cfg.action_dim, tuple(cfg.adversary_hidden_dims), cfg.action_dim
        )

    def predict(self, history, key):
        return self.network(history)[0]

    def adversary_loss(self, embedding: Tensor, previous: Tensor, current: Tensor) -> Tensor:
        """Per-sample error of the adversary's a_{t-1} prediction, (B,)."""
        prediction = self.adversary(torch.cat([embedding, current], dim=-1))
        return F.mse_loss(prediction, previous, reduction="none").mean(-1)

    def forward(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        action, hiddens = self.network(self.split_batch(batch)[0])
        bc = self.bc_loss(action, current)
        reversed_embedding = _GradientReversal.apply(hiddens[-1], self.config.adversary_weight)
        adversary = self.adversary_loss(reversed_embedding, previous, current)
        info = {"bc_loss": bc.mean().item(), "adversary_loss": adversary.mean().item()}
        return reduce_loss(bc + adversary, reduction), info


class RAPPolicy(_BaselinePolicy):
    """History module predicts a_t - a_{t-1}; the single-frame module predicts a_t from k(x) and the
    history embedding (stop-gradient)."""

    config_class = RAPConfig
    name = "rap"

    def build(self) -> None:
        self.history_module = self.history_network()
        self.frame_module = self.key_network(fusion_dim=self.config.hidden_dims[-1], fusion_stage="late")

    def history_embedding_module(self):
        return self.history_module.trunk[-1]

    def residual_and_embedding(self, history: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        residual, hiddens = self.history_module(history)
        return residual, hiddens[-1]

    def predict(self, history, key):
        _, embedding = self.residual_and_embedding(history)
        return self.frame_module(key, embedding.detach())[0]

    def residual_action(self, batch: dict[str, Tensor]) -> Tensor:
        """The history module's own estimate of a_t: previous action + predicted residual."""
        previous, _ = self.previous_and_current_actions(batch)
        residual, _ = self.residual_and_embedding(self.split_batch(batch)[0])
        return previous + residual

    def forward(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        history, key = self.split_batch(batch)
        residual, embedding = self.residual_and_embedding(history)
        residual_loss = self.bc_loss(residual, current - previous)
        action_loss = self.bc_loss(self.frame_module(key, embedding.detach())[0], current)
        info = {"bc_loss": action_loss.mean().item(), "residual_loss": residual_loss.mean().item()}
        return reduce_loss(action_loss + self.config.residual_loss_weight * residual_loss, reduction), info


class PALRPolicy(_BaselinePolicy):
    """BC-OH regularised with HSCIC(history embedding, a_{t-1} | a_t)."""

    config_class = PALRConfig
    name = "palr"

    def build(self) -> None:
        self.network = self.history_network()

    def predict(self, history, key):
        return self.network(history)[0]

    def forward(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        action, hiddens = self.network(self.split_batch(batch)[0])
        bc = self.bc_loss(action, current)
        regulariser = hscic(hiddens[-1], previous, current, ridge=self.config.hscic_ridge)
        info = {"bc_loss": bc.mean().item(), "hscic": regulariser.item()}
        return reduce_loss(bc + self.config.hscic_weight * regulariser, reduction), info
