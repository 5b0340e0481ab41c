"""The plugin's gymnasium ids, registered once, when :mod:`lerobot_primenet.envs` is imported. Entry
points are strings, so highway-env (metaworld) is imported only when a driving (MetaWorld) env is made."""

import gymnasium as gym

from .configuration_metaworld_small import GYM_ID as METAWORLD_SMALL_GYM_ID
from .mujoco_pomdp import GYM_ID as MUJOCO_POMDP_GYM_ID
from .urban_driving_spec import GYM_ID as URBAN_DRIVING_GYM_ID

ENTRY_POINTS = {
    MUJOCO_POMDP_GYM_ID: "lerobot_primenet.envs.mujoco_pomdp:make_mujoco_pomdp_env",
    URBAN_DRIVING_GYM_ID: "lerobot_primenet.envs.urban_driving:make_urban_driving_env",
    METAWORLD_SMALL_GYM_ID: "lerobot_primenet.envs.metaworld_small:make_metaworld_small_env",
}


def register_gym_envs() -> None:
    """Register every id of :data:`ENTRY_POINTS` not yet in gymnasium's registry."""
    for gym_id, entry_point in ENTRY_POINTS.items():
        if gym_id not in gym.registry:
            gym.register(id=gym_id, entry_point=entry_point, disable_env_checker=True)
