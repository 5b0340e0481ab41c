"""Baseline policies, one class per method, all on the plugin's shared backbones and history queue.

Shapes as in :mod:`lerobot_primenet.common.modeling_history`.
"""

from __future__ import annotations

from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from .common.backbones import PolicyNetwork
from .common.modeling_history import HistoryPolicyMixin, reduce_loss
from .configuration_baselines import BCConfig


class BCPolicy(HistoryPolicyMixin, PreTrainedPolicy):
    """Behavioral cloning: a single PolicyNetwork on the history (BC-OH) or the key input (BC-SO)."""

    config_class = BCConfig
    name = "bc"

    def __init__(self, config: BCConfig, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        n_frames = config.n_obs_steps if config.observation_input == "history" else len(config.key_frame_indices)
        self.network = PolicyNetwork(n_frames=n_frames, **config.backbone_kwargs())
        self.reset()

    def predict(self, history: dict[str, Tensor], key: dict[str, Tensor]) -> Tensor:
        return self.network(history if self.config.observation_input == "history" else key)[0]

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        loss = self.bc_loss(self.predict(*self.split_batch(batch)), self.target_actions(batch))
        return reduce_loss(loss, reduction), {"bc_loss": loss.mean().item()}
