"""Configuration of the History-dropout policy; modeling: :mod:`.modeling_history_dropout`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig


@PreTrainedConfig.register_subclass("history_dropout")
@dataclass
class HistoryDropoutConfig(HistoryBCConfig):
    """History-dropout (Bansal et al., ChauffeurNet, RSS 2019 / arXiv 2018): BC-OH with dropout on the
    historical frames -- every frame that is not part of the key input (the current frame).

    State entries are dropped element-wise; image frames channel-wise (whole channels erased, as the
    paper describes). Active only in training mode.
    """

    # Probability of erasing each historical state entry / image channel during training.
    history_dropout_p: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.history_dropout_p < 1.0:
            raise ValueError(f"`history_dropout_p` must be in [0, 1), got {self.history_dropout_p}.")
