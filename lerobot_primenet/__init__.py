"""lerobot_primenet: PrimeNet (Wen et al., ICML 2022) as a LeRobot policy plugin.

Importing the package registers, with LeRobot's registries:
* the policy type ``primenet`` (:class:`PrimeNetConfig` / :class:`PrimeNetPolicy`) and the baselines of
  :mod:`lerobot_primenet.configuration_baselines` (``bc``, ...), all on the same backbones,
* the processor step ``primenet_key_input`` (saved in ``policy_preprocessor.json``),
* the env type ``mujoco_pomdp`` and the gymnasium id ``lerobot_primenet/MujocoPOMDP-v0``.

The modeling module is imported lazily by LeRobot (``configuration_*`` -> ``modeling_*`` convention).
"""

from .common.processor_history import PrimeNetKeyInputProcessorStep, PrimeNetObservationCheckProcessorStep
from .configuration_baselines import BCConfig
from .configuration_primenet import PrimeNetConfig
from .envs import MujocoPOMDPEnv
from .processor_primenet import make_primenet_pre_post_processors

__version__ = "0.1.0"

__all__ = [
    "BCConfig",
    "MujocoPOMDPEnv",
    "PrimeNetConfig",
    "PrimeNetKeyInputProcessorStep",
    "PrimeNetObservationCheckProcessorStep",
    "make_primenet_pre_post_processors",
]
