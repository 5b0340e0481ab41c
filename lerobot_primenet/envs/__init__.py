"""Env types of the plugin: MuJoCo locomotion with partial observability (``mujoco_pomdp``)."""

from .configuration_mujoco_pomdp import MujocoPOMDPEnv
from .mujoco_pomdp import (
    POMDP_MODES,
    MujocoPOMDPWrapper,
    make_mujoco_pomdp_env,
    register_gym_env,
    velocity_indices,
)

register_gym_env()

__all__ = [
    "POMDP_MODES",
    "MujocoPOMDPEnv",
    "MujocoPOMDPWrapper",
    "make_mujoco_pomdp_env",
    "register_gym_env",
    "velocity_indices",
]
