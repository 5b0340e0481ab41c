"""The bc policy (the method, its sources and its options: the config class in :mod:`.configuration_bc`)."""

from ...common.modeling_history import HistoryPolicy
from .configuration_bc import BCConfig


class BCPolicy(HistoryPolicy):
    """Behavioral cloning: one PolicyNetwork on the history (BC-OH) or the key input (BC-SO)."""

    config_class = BCConfig

    def __init__(self, config: BCConfig, **kwargs):
        super().__init__(config, **kwargs)

    name = "bc"

    def build(self) -> None:
        self.network = (
            self.history_network() if self.config.observation_input == "history" else self.key_network()
        )

    def predict(self, history, key):
        return self.network(history if self.config.observation_input == "history" else key)[0]
