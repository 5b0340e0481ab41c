"""Configuration of the Past Action Leakage Regularisation (PALR) policy; modeling: :mod:`.modeling_palr`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig


@PreTrainedConfig.register_subclass("palr")
@dataclass
class PALRConfig(HistoryBCConfig):
    """Past Action Leakage Regularisation (Seo et al., NeurIPS 2023).

    BC-OH plus alpha * HSCIC(phi, a_{t-1} | a_t): the Hilbert-Schmidt conditional independence criterion
    (Park & Muandet, 2020) between the history embedding phi and the previous action given the current
    action, estimated on each batch with Gaussian kernels (bandwidth: median heuristic) and kernel
    ridge regression on a_t (ridge `hscic_ridge`).
    """

    hscic_weight: float = 1.0  # alpha
    hscic_ridge: float = 1e-2  # ridge regulariser of the conditional mean embedding

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.hscic_weight < 0 or self.hscic_ridge <= 0:
            raise ValueError("`hscic_weight` must be >= 0 and `hscic_ridge` > 0.")

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} and a_t."""
        return [-1, 0]
