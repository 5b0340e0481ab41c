"""Configuration of the behavioral cloning (vanilla BC / key-input-only BC) policy; modeling: :mod:`.modeling_bc`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig, check_choice

OBSERVATION_INPUT_CHOICES = ("history", "key")


@PreTrainedConfig.register_subclass("bc")
@dataclass
class BCConfig(HistoryBCConfig):
    """Plain behavioral cloning (the paper's "vanilla BC" and "key-input-only").

    ``observation_input="history"`` is BC from the observation history (BC-OH, the copycat-prone
    baseline); ``"key"`` is BC from the key input only (BC-SO, the current frame by default).
    """

    # What the network sees: "history" (BC-OH) or "key" = k(x) (BC-SO).
    observation_input: str = "history"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("observation_input", self.observation_input, OBSERVATION_INPUT_CHOICES)
