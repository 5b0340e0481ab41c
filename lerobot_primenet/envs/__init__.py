"""Env types of the plugin: MuJoCo locomotion with partial observability (``mujoco_pomdp``),
image-based urban driving on highway-env (``urban_driving``) and LeRobot's MetaWorld rendered small
(``metaworld_small``); highway-env and metaworld are imported only when such an env is built.
Importing this package registers the ``EnvConfig`` types with LeRobot and their gymnasium ids."""

from .configuration_metaworld_small import MetaworldSmallEnv
from .configuration_mujoco_pomdp import MujocoPOMDPEnv
from .configuration_urban_driving import UrbanDrivingEnv
from .mujoco_pomdp import POMDP_MODES, MujocoPOMDPWrapper, make_mujoco_pomdp_env, velocity_indices
from .registration import register_gym_envs

register_gym_envs()

__all__ = [
    "POMDP_MODES",
    "MetaworldSmallEnv",
    "MujocoPOMDPEnv",
    "MujocoPOMDPWrapper",
    "UrbanDrivingEnv",
    "make_mujoco_pomdp_env",
    "velocity_indices",
]
