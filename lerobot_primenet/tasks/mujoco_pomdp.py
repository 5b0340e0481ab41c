"""The ``mujoco_pomdp`` task: gymnasium MuJoCo locomotion seen through a POMDP, state observations,
experts trained with stable-baselines3 (shipped by name)."""

from __future__ import annotations

from dataclasses import replace

from ..envs.configuration_mujoco_pomdp import MujocoPOMDPEnv
from ..envs.mujoco_pomdp import OBSERVATION_KEYS
from .base import RecordingEnv, Task, make_env, register_task

# the paper's demonstration sizes (section 4.2 and appendix G): 20k samples on Hopper, 10k on the others
PAPER_FRAMES = {"Hopper-v5": 20_000, "HalfCheetah-v5": 10_000, "Ant-v5": 10_000, "Walker2d-v5": 10_000}


def action_feature(names: list[str]) -> dict:
    """The dataset feature of a float action vector with these dimension names."""
    return {"dtype": "float32", "shape": (len(names),), "names": names}


class MujocoPOMDPTask(Task):
    env_type = "mujoco_pomdp"
    benchmark_fields = ("task", "pomdp", "episode_length")
    method_fields = ("observation_keys",)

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

    def evaluation_env(self, env_cfg: MujocoPOMDPEnv) -> MujocoPOMDPEnv:
        """No rendering: a sweep's evaluation keeps scores only."""
        return replace(env_cfg, render_every=0)

    def setting(self, env_cfg: MujocoPOMDPEnv, suites: list[str]) -> tuple[str, str]:
        return env_cfg.task, env_cfg.pomdp

    def default_frames(self, env_cfg: MujocoPOMDPEnv) -> int:
        return PAPER_FRAMES.get(env_cfg.task, 10_000)

    def expert(self, env_cfg: MujocoPOMDPEnv, name: str = "shipped"):
        """``"shipped"``: the task's shipped expert; ``"shipped:<name>"``: the shipped expert ``name``
        (e.g. ``shipped:Hopper-v5-ppo``); anything else: the path stem of an exported expert. It must
        have been trained on the env's task."""
        from ..experts.expert import Expert

        if name == "shipped":
            expert = Expert.shipped(env_cfg.task)
        elif name.startswith("shipped:"):
            expert = Expert.shipped(name.removeprefix("shipped:"))
        else:
            expert = Expert.load(name)
        if expert.env_id != env_cfg.task:
            raise ValueError(f"Expert {name!r} was trained on {expert.env_id}, not on {env_cfg.task}.")
        return expert


register_task(MujocoPOMDPTask())
