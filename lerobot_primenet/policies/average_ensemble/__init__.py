"""The average_ensemble policy type: Average-ensemble."""

from ...common.method_registry import MethodInfo, register_method
from ..primenet import PRIMENET_CITATION
from .configuration_average_ensemble import AverageEnsembleConfig

__all__ = ["AverageEnsembleConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="average_ensemble",
        config_class=AverageEnsembleConfig,
        summary=("**Average-ensemble** of a BC-OH and a BC-SO network (PrimeNet paper, appendix E)."),
        citation=PRIMENET_CITATION,
    )
)
