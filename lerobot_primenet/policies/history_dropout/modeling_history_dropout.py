"""The history_dropout policy (the method, its sources and its options: the config class in :mod:`.configuration_history_dropout`)."""

import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from ...common.modeling_history import HistoryPolicy
from .configuration_history_dropout import HistoryDropoutConfig


class HistoryDropoutPolicy(HistoryPolicy):
    """BC-OH with dropout on the frames that are not the key input, in training mode only."""

    config_class = HistoryDropoutConfig

    def __init__(self, config: HistoryDropoutConfig, **kwargs):
        super().__init__(config, **kwargs)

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
