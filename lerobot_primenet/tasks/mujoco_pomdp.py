"""The ``mujoco_pomdp`` task: gymnasium MuJoCo locomotion seen through a POMDP, state observations,
experts trained with stable-baselines3 (shipped by name)."""

from __future__ import annotations

from ..envs.configuration_mujoco_pomdp import MujocoPOMDPEnv
from ..envs.mujoco_pomdp import OBSERVATION_KEYS
from .base import RecordingEnv, Task, make_env, register_task


def action_feature(names: list[str]) -> dict:
    """The dataset feature of a float action vector with these dimension names."""
    return {"dtype": "float32", "shape": (len(names),), "names": names}


class MujocoPOMDPTask(Task):
    env_type = "mujoco_pomdp"

    def recording(self, env_cfg: MujocoPOMDPEnv, use_videos: bool = False) -> RecordingEnv:
        env = make_env(env_cfg)
        keys = tuple(env_cfg.observation_keys)
        obs_dim = env.observation_space[keys[0]].shape[0]
        names = [f"obs_{i}" for i in range(obs_dim)]
        features = {
            OBSERVATION_KEYS[k]: {"dtype": "float32", "shape": (obs_dim,), "names": names} for k in keys
        }
        features["action"] = action_feature([f"act_{i}" for i in range(env.action_space.shape[0])])
        settings = {
            "task": env_cfg.task,
            "pomdp": env_cfg.pomdp,
            "velocity_noise_std": env_cfg.velocity_noise_std,
            "observation_keys": list(keys),
            "contact_forces": env_cfg.contact_forces,
            "frame_skip": env_cfg.frame_skip,
        }
        return RecordingEnv(
            env,
            features,
            lambda obs, info: {OBSERVATION_KEYS[k]: obs[k] for k in keys},
            lambda obs: obs[keys[0]],
            f"{env_cfg.task} ({env_cfg.pomdp})",
            settings,
        )

    def expert(self, env_cfg: MujocoPOMDPEnv, name: str = "shipped"):
        """``"shipped"``: the task's shipped expert; ``"shipped:<name>"``: the shipped expert ``name``
        (e.g. ``shipped:Hopper-v5-ppo``); anything else: the path stem of an exported expert."""
        from ..experts.expert import Expert

        if name == "shipped":
            return Expert.shipped(env_cfg.task)
        if name.startswith("shipped:"):
            return Expert.shipped(name.removeprefix("shipped:"))
        return Expert.load(name)


register_task(MujocoPOMDPTask())
