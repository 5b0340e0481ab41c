"""The rap policy (the method, its sources and its options: the config class in :mod:`.configuration_rap`)."""

from torch import Tensor

from ...common.modeling_history import HistoryPolicy, reduce_loss
from .configuration_rap import RAPConfig


class RAPPolicy(HistoryPolicy):
    """History module predicts a_t - a_{t-1}; the single-frame module predicts a_t from k(x) and the
    history embedding (stop-gradient)."""

    config_class = RAPConfig

    def __init__(self, config: RAPConfig, **kwargs):
        super().__init__(config, **kwargs)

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

    def compute_loss(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        history, key = self.split_batch(batch)
        residual, embedding = self.residual_and_embedding(history)
        residual_loss = self.bc_loss(residual, current - previous)
        action_loss = self.bc_loss(self.frame_module(key, embedding.detach())[0], current)
        info = {"bc_loss": action_loss.mean().item(), "residual_loss": residual_loss.mean().item()}
        return reduce_loss(action_loss + self.config.residual_loss_weight * residual_loss, reduction), info
