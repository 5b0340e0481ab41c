"""Configuration of the Residual Action Prediction (RAP) policy; modeling: :mod:`.modeling_rap`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig


@PreTrainedConfig.register_subclass("rap")
@dataclass
class RAPConfig(HistoryBCConfig):
    """Residual Action Prediction (Chuang et al., "Resolving Copycat Problems in Visual Imitation
    Learning via Residual Action Prediction", ECCV 2022).

    A history module encodes x and predicts the action residual a_t - a_{t-1} (so its features describe
    how the action changes, not what it was). A single-frame module sees k(x) and the history embedding
    with stop-gradient and predicts a_t, which is the policy's action. The previous action plus the
    predicted residual is a second estimate of a_t, reported in training logs.
    """

    residual_loss_weight: float = 1.0

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} (for the residual target) and a_t."""
        return [-1, 0]
