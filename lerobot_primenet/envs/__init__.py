"""Env types of the plugin: MuJoCo locomotion with partial observability (``mujoco_pomdp``) and
image-based urban driving on highway-env (``urban_driving``; highway-env is imported only when built).
Importing this package registers both ``EnvConfig`` types with LeRobot and their gymnasium ids."""

from .configuration_mujoco_pomdp import MujocoPOMDPEnv
from .configuration_urban_driving import UrbanDrivingEnv
from .mujoco_pomdp import POMDP_MODES, MujocoPOMDPWrapper, make_mujoco_pomdp_env, velocity_indices
from .registration import register_gym_envs

register_gym_envs()

__all__ = [
    "POMDP_MODES",
    "MujocoPOMDPEnv",
    "MujocoPOMDPWrapper",
    "UrbanDrivingEnv",
    "make_mujoco_pomdp_env",
    "velocity_indices",
]
