"""The palr policy (the method, its sources and its options: the config class in :mod:`.configuration_palr`)."""

from ...common.kernels import hscic
from ...common.modeling_history import HistoryPolicy, reduce_loss
from .configuration_palr import PALRConfig


class PALRPolicy(HistoryPolicy):
    """BC-OH regularised with HSCIC(history embedding, a_{t-1} | a_t)."""

    config_class = PALRConfig

    def __init__(self, config: PALRConfig, **kwargs):
        super().__init__(config, **kwargs)

    name = "palr"

    def build(self) -> None:
        self.network = self.history_network()

    def predict(self, history, key):
        return self.network(history)[0]

    def compute_loss(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        action, hiddens = self.network(self.split_batch(batch)[0])
        bc = self.bc_loss(action, current)
        regulariser = hscic(hiddens[-1], previous, current, ridge=self.config.hscic_ridge)
        info = {"bc_loss": bc.mean().item(), "hscic": regulariser.item()}
        return reduce_loss(bc + self.config.hscic_weight * regulariser, reduction), info
