"""The bc policy type: behavioral cloning (vanilla BC / key-input-only BC)."""

from ...common.method_registry import MethodInfo, register_method
from ..primenet import PRIMENET_CITATION
from .configuration_bc import BCConfig

__all__ = ["BCConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="bc",
        config_class=BCConfig,
        summary=(
            "**Behavioral cloning** from the observation history (BC-OH) or, with "
            "`observation_input=key`, from the key input only (BC-SO): the baselines of the PrimeNet "
            "paper."
        ),
        citation=PRIMENET_CITATION,
        variants=({}, {"observation_input": "key"}),
    )
)
