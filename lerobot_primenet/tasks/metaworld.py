"""The ``metaworld_small`` task: LeRobot's MetaWorld tasks recorded as the camera image and the 4-dim
hand state a policy sees, MetaWorld's scripted policy (on the full state) as the expert, scored by
success rate and the steps a successful episode took."""

from __future__ import annotations

import numpy as np
from lerobot.utils.constants import OBS_IMAGE, OBS_STATE

from ..envs.configuration_metaworld_small import MetaworldSmallEnv
from .base import RecordingEnv, Task, make_env, register_task
from .mujoco_pomdp import action_feature
from .urban_driving import EXPERT_STATE_KEY

STATE_NAMES = ["hand_x", "hand_y", "hand_z", "gripper"]  # agent_pos: the first 4 entries of the state
ACTION_NAMES = ["dx", "dy", "dz", "grip"]
# MetaWorld v3's full state: hand xyz and gripper, two objects' position and quaternion, the previous
# frame's copy of those 18, and the goal position
FULL_STATE_DIM = 39
HAND, PREVIOUS_HAND, OBJECT, GOAL = slice(0, 3), slice(18, 21), slice(4, 7), slice(36, 39)


class ScriptedExpert:
    """MetaWorld's scripted policy of a task on the full state, its action clipped to the [-1, 1] the env
    applies (the raw action often exceeds it), so the recorded label is the action executed."""

    def __init__(self, task: str):
        from lerobot.envs.metaworld import TASK_POLICY_MAPPING

        self.policy = TASK_POLICY_MAPPING[task.removeprefix("metaworld-")]()

    def __call__(self, true_observation: np.ndarray) -> np.ndarray:
        action = self.policy.get_action(np.asarray(true_observation, dtype=np.float64))
        return np.clip(action, -1.0, 1.0).astype(np.float32)


class MetaworldTask(Task):
    env_type = "metaworld_small"
    benchmark_fields = ("task", "episode_length")
    probe_shortcuts = ("hand_velocity",)
    # a benchmark's one suite is its task, so its table reports success per task
    suite_label = "task"
    suite_metrics = {"pc_success": ("success %", 0), "steps_to_success": ("steps to success", 0)}

    def recording(self, env_cfg: MetaworldSmallEnv, use_videos: bool = False) -> RecordingEnv:
        from lerobot.envs.metaworld import DIFFICULTY_TO_TASKS

        if "," in env_cfg.task or env_cfg.task in DIFFICULTY_TO_TASKS:
            raise ValueError(f"A recording takes one MetaWorld task (e.g. push-v3), not {env_cfg.task!r}.")
        env = make_env(env_cfg)
        size = env_cfg.image_size
        features = {
            OBS_IMAGE: {
                "dtype": "video" if use_videos else "image",
                "shape": (size, size, 3),
                "names": ["height", "width", "channels"],
            },
            OBS_STATE: {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES},
            "action": action_feature(ACTION_NAMES),
            # the full state, for probes and diagnostics; not an "observation." key, so no policy reads it
            EXPERT_STATE_KEY: {
                "dtype": "float32",
                "shape": (FULL_STATE_DIM,),
                "names": [f"state_{i}" for i in range(FULL_STATE_DIM)],
            },
        }

        def frame(obs: dict, info: dict) -> dict:
            return {
                OBS_IMAGE: obs["pixels"],
                OBS_STATE: np.asarray(obs["agent_pos"], dtype=np.float32),
                EXPERT_STATE_KEY: np.asarray(info["true_observation"], dtype=np.float32),
            }

        return RecordingEnv(
            env,
            features,
            frame,
            lambda obs: obs["pixels"],
            env.unwrapped.task_description,
            {**env_cfg.gym_kwargs, "storage": features[OBS_IMAGE]["dtype"]},
        )

    def expert(self, env_cfg: MetaworldSmallEnv, name: str = "shipped"):
        if name != "shipped":
            raise ValueError(
                f"metaworld_small has one expert, MetaWorld's scripted policy (shipped), not {name!r}."
            )
        return ScriptedExpert(env_cfg.task)

    def evaluation_suites(self, env_cfg: MetaworldSmallEnv) -> dict[str, MetaworldSmallEnv]:
        return {env_cfg.task: env_cfg}

    def suite_metric(self, summary: dict, key: str) -> float:
        """Steps to success is NaN where no episode succeeded (the table leaves it out of the mean)."""
        value = summary[key]
        return float("nan") if value is None else value

    def episode_metrics(self, env, n_episodes: int) -> dict:
        """The mean steps to success over the episodes that succeeded (None where none did)."""
        episodes = [e for sub in getattr(env, "envs", []) for e in getattr(sub.unwrapped, "episode_log", [])]
        if len(episodes) != n_episodes:
            raise RuntimeError(f"{len(episodes)} episode logs for {n_episodes} evaluated episodes.")
        steps = [e["steps"] for e in episodes if e["is_success"]]
        return {"steps_to_success": float(np.mean(steps)) if steps else None}

    def probe_targets(self, expert_state):
        """The hand's displacement over the last step (motion: what a frame stack adds) and what the
        scripted policy acts on and a frame must show: the first object's position and the goal's."""
        return {
            "hand_velocity": expert_state[:, HAND] - expert_state[:, PREVIOUS_HAND],
            "object_position": expert_state[:, OBJECT],
            "goal_position": expert_state[:, GOAL],
        }

    def setting(self, env_cfg: MetaworldSmallEnv, suites: list[str]) -> tuple[str, str]:
        return env_cfg.task, f"{env_cfg.image_size}x{env_cfg.image_size} frames + hand state"


register_task(MetaworldTask())
