"""A method defined in one module, as a new method of the plugin would be: config, policy and processor
factory side by side, registered with LeRobot and with the plugin's method registry. Imported only by
tests/test_method_registry.py, which checks that nothing else has to change for it to work."""

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_primenet.common.configuration_history import HistoryBCConfig
from lerobot_primenet.common.method_registry import MethodInfo, register_method
from lerobot_primenet.common.modeling_history import HistoryPolicy
from lerobot_primenet.common.processor_history import make_history_pre_post_processors


@PreTrainedConfig.register_subclass("toy_mean_frame")
@dataclass
class ToyMeanFrameConfig(HistoryBCConfig):
    """BC on the mean of the history's frames."""


class ToyMeanFramePolicy(HistoryPolicy):
    """One MLP on the frame-averaged history."""

    config_class = ToyMeanFrameConfig
    name = "toy_mean_frame"

    def __init__(self, config: ToyMeanFrameConfig, **kwargs):
        super().__init__(config, **kwargs)

    def build(self) -> None:
        self.network = self.key_network()

    def predict(self, history, key):
        mean = {
            name: window.mean(dim=1, keepdim=True).expand_as(key[name]) for name, window in history.items()
        }
        return self.network(mean)[0]


make_toy_mean_frame_pre_post_processors = make_history_pre_post_processors

METHOD = register_method(
    MethodInfo(
        policy_type="toy_mean_frame",
        config_class=ToyMeanFrameConfig,
        summary="**Toy mean-frame BC**: an MLP on the average of the history's frames.",
        citation="@misc{toy2026mean,\n  title = {A toy method},\n  year = {2026}\n}",
    )
)
