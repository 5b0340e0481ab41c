"""Configuration of the Average-ensemble policy; modeling: :mod:`.modeling_average_ensemble`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig


@PreTrainedConfig.register_subclass("average_ensemble")
@dataclass
class AverageEnsembleConfig(HistoryBCConfig):
    """Average-ensemble (paper appendix E): the mean of a BC-OH and a BC-SO action at test time.

    Both members have this config's backbone and are trained side by side on the same batches, each
    with its own BC loss. Their parameters and losses do not interact and Adam is per-parameter, so
    this is exactly two separately trained BC models whose outputs are averaged.
    """
