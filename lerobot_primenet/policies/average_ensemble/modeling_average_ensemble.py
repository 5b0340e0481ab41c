"""The average_ensemble policy (the method, its sources and its options: the config class in :mod:`.configuration_average_ensemble`)."""

from ...common.modeling_history import HistoryPolicy, reduce_loss
from .configuration_average_ensemble import AverageEnsembleConfig


class AverageEnsemblePolicy(HistoryPolicy):
    """Mean of a BC-OH and a BC-SO network's actions; each trained with its own BC loss."""

    config_class = AverageEnsembleConfig

    def __init__(self, config: AverageEnsembleConfig, **kwargs):
        super().__init__(config, **kwargs)

    name = "average_ensemble"

    def build(self) -> None:
        self.history_member = self.history_network()
        self.key_member = self.key_network()

    def predict(self, history, key):
        return 0.5 * (self.history_member(history)[0] + self.key_member(key)[0])

    def history_embedding_module(self):
        return self.history_member.trunk[-1]

    def compute_loss(self, batch, reduction: str = "mean"):
        history, key = self.split_batch(batch)
        target = self.target_actions(batch)
        history_loss = self.bc_loss(self.history_member(history)[0], target)
        key_loss = self.bc_loss(self.key_member(key)[0], target)
        info = {"history_member_loss": history_loss.mean().item(), "key_member_loss": key_loss.mean().item()}
        return reduce_loss(history_loss + key_loss, reduction), info
