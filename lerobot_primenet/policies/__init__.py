"""The plugin's policy types, one sub-package per method (LeRobot's layout: ``configuration_<type>.py``,
``modeling_<type>.py``, ``processor_<type>.py``).

Importing this package registers every method with LeRobot (its config class, found by ``--policy.type``;
LeRobot imports the modeling and processor modules lazily, by naming convention) and with the plugin's
:data:`~lerobot_primenet.common.method_registry.METHODS`. A new method is a sub-package whose
``__init__`` registers a :class:`~lerobot_primenet.common.method_registry.MethodInfo`, plus its import
below.
"""

from ..common.method_registry import METHODS, MethodInfo, get_method, method_variants, register_method
from . import average_ensemble, bc, fca, history_dropout, keyframe, palr, primenet, rap  # noqa: F401

__all__ = ["METHODS", "MethodInfo", "get_method", "method_variants", "register_method"]
