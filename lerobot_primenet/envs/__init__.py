"""Env types of the plugin: MuJoCo locomotion with partial observability (``mujoco_pomdp``) and
image-based urban driving on highway-env (``urban_driving``; highway-env is imported only when built)."""

from .configuration_mujoco_pomdp import MujocoPOMDPEnv
from .configuration_urban_driving import UrbanDrivingEnv
from .configuration_urban_driving import register_gym_env as register_urban_driving_gym_env
from .mujoco_pomdp import (
    POMDP_MODES,
    MujocoPOMDPWrapper,
    make_mujoco_pomdp_env,
    register_gym_env,
    velocity_indices,
)

register_gym_env()
register_urban_driving_gym_env()

__all__ = [
    "POMDP_MODES",
    "MujocoPOMDPEnv",
    "MujocoPOMDPWrapper",
    "UrbanDrivingEnv",
    "make_mujoco_pomdp_env",
    "register_gym_env",
    "velocity_indices",
]
