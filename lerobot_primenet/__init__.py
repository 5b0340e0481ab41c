"""lerobot_primenet: PrimeNet (Wen et al., ICML 2022) as a LeRobot policy plugin.

Importing the package registers, with LeRobot's registries:
* the policy type ``primenet`` (:class:`PrimeNetConfig` / ``PrimeNetPolicy``) and its baselines (``bc``,
  ``fca``, ...), one sub-package each under :mod:`lerobot_primenet.policies`, all on the same backbones,
* the processor step ``primenet_key_input`` (saved in ``policy_preprocessor.json``),
* the env type ``mujoco_pomdp`` and the gymnasium id ``lerobot_primenet/MujocoPOMDP-v0``.

The modeling modules are imported lazily by LeRobot (``configuration_*`` -> ``modeling_*`` convention).
"""

from .common.processor_history import PrimeNetKeyInputProcessorStep, PrimeNetObservationCheckProcessorStep
from .envs import MujocoPOMDPEnv
from .policies import METHODS
from .policies.bc import BCConfig
from .policies.primenet import PrimeNetConfig
from .policies.primenet.processor_primenet import make_primenet_pre_post_processors

__version__ = "0.1.0"

__all__ = [
    "BCConfig",
    "METHODS",
    "MujocoPOMDPEnv",
    "PrimeNetConfig",
    "PrimeNetKeyInputProcessorStep",
    "PrimeNetObservationCheckProcessorStep",
    "make_primenet_pre_post_processors",
]
