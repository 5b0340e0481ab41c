"""The ``urban_driving`` task: image-based driving on highway-env (the CARLA stand-in), recorded as one
frame per step plus the privileged state, the rule-based driver as expert, evaluated per traffic level
with CARLA NoCrash's route metrics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import PIL.Image
from lerobot.utils.constants import OBS_STATE

from ..envs.configuration_urban_driving import (
    DRIVING_DART_NOISE,
    IMAGE_KEY,
    PRIVILEGED_FEATURES,
    TRAFFIC_LEVELS,
    UrbanDrivingEnv,
)
from ..envs.mujoco_pomdp import OBSERVATION_KEYS
from .base import RecordingEnv, Task, make_env, register_task
from .mujoco_pomdp import action_feature

EXPERT_STATE_KEY = "expert.state"  # the privileged state of each frame (PRIVILEGED_FEATURES)


DRIVING_FRAMES = 100_000  # demonstration transitions of the driving benchmark
# a sweep's demonstrations (and DAgger's rollouts) draw one traffic level per route
DEMONSTRATION_TRAFFIC = "mixed"
# CARLA NoCrash's route metrics, per traffic level in a report (success first: the level's headline)
NOCRASH_METRICS = {
    "pc_success": ("success %", 0),
    "pc_timeout": ("timeout %", 0),
    "pc_collision": ("collision %", 0),
    "pc_off_road": ("off-road %", 0),
    "progress": ("progress %", 0),
    "red_lights_per_route": ("red lights / route", 2),
}


def route_summary(routes: list[dict]) -> dict:
    """CARLA NoCrash's metrics over routes: % success / collision / timeout (+ off-road), mean % progress.
    ``pc_timeout_standstill`` is the share of routes that timed out standing still (longer than the env's
    ``standstill_limit_s``): the car stopped and did not get going again, the inertia problem."""
    n = len(routes)
    return {
        "pc_success": 100.0 * sum(r["is_success"] for r in routes) / n,
        "pc_collision": 100.0 * sum(r["collision"] for r in routes) / n,
        "pc_off_road": 100.0 * sum(r["off_road"] for r in routes) / n,
        "pc_timeout": 100.0 * sum(r["timeout"] for r in routes) / n,
        "pc_timeout_standstill": 100.0 * sum(r["outcome"] == "timeout_standstill" for r in routes) / n,
        "n_timeout": int(sum(r["timeout"] for r in routes)),
        "progress": float(sum(r["progress"] for r in routes) / n),
        "red_light_violations": int(sum(r["red_light_violations"] for r in routes)),
    }


def observation_layout(policy_config) -> dict:
    """``UrbanDrivingEnv`` options matching a policy's inputs: ``image_channels`` from its frame's
    shape (C, H, W), ``blank_state`` if it takes ``observation.state``."""
    features = policy_config.input_features
    if IMAGE_KEY not in features:
        raise ValueError(
            f"The policy has no {IMAGE_KEY!r} input (it has {sorted(features)}): not a driving policy."
        )
    return {"image_channels": int(features[IMAGE_KEY].shape[0]), "blank_state": OBS_STATE in features}


class UrbanDrivingTask(Task):
    env_type = "urban_driving"
    benchmark_fields = ("episode_length",)
    suite_label = "traffic level"
    episode_label = "routes"
    suite_metrics = NOCRASH_METRICS
    # the copycat diagnostics' speed (from the privileged state) and brake (the action's accel dimension)
    diagnostics_options = {"accel_index": 1, "speed_key": EXPERT_STATE_KEY}
    probe_shortcuts = ("speed",)

    def recording(self, env_cfg: UrbanDrivingEnv, use_videos: bool = False) -> RecordingEnv:
        env = make_env(env_cfg)
        h, w, c = env_cfg.frame_height, env_cfg.frame_width, env_cfg.image_channels
        features = {
            IMAGE_KEY: {
                "dtype": "video" if use_videos else "image",
                "shape": (h, w, c),
                "names": ["height", "width", "channels"],
            },
            "action": action_feature(["steer", "accel"]),
            # the privileged state, for analysis and diagnostics (e.g. do(x) on moving samples); not an
            # "observation." key, so no policy ever receives it
            EXPERT_STATE_KEY: {
                "dtype": "float32",
                "shape": (len(PRIVILEGED_FEATURES),),
                "names": list(PRIVILEGED_FEATURES),
            },
        }
        if env_cfg.blank_state:
            features[OBSERVATION_KEYS["agent_pos"]] = {"dtype": "float32", "shape": (1,), "names": ["blank"]}

        def frame(obs: dict, info: dict) -> dict:
            top = obs["pixels"]["top"]
            # 8-bit grayscale goes in as a PIL "L" image (LeRobot's array path takes 1-channel arrays as depth)
            row = {
                IMAGE_KEY: PIL.Image.fromarray(top[..., 0], mode="L") if c == 1 else top,
                EXPERT_STATE_KEY: np.asarray(info["true_observation"], dtype=np.float32),
            }
            if env_cfg.blank_state:
                row[OBSERVATION_KEYS["agent_pos"]] = obs["agent_pos"]
            return row

        return RecordingEnv(
            env,
            features,
            frame,
            lambda obs: obs["pixels"]["top"],
            env.unwrapped.task_description,
            {"task": env_cfg.task, **env_cfg.gym_kwargs, "storage": features[IMAGE_KEY]["dtype"]},
        )

    def demonstration_env(self, env_cfg: UrbanDrivingEnv) -> UrbanDrivingEnv:
        return replace(env_cfg, traffic=DEMONSTRATION_TRAFFIC)

    def default_frames(self, env_cfg: UrbanDrivingEnv) -> int:
        return DRIVING_FRAMES

    def demonstration_noise(self, env_cfg: UrbanDrivingEnv) -> tuple[float, float]:
        """Bursts of DART noise on 10% of the steps, so the demonstrations show recoveries."""
        return DRIVING_DART_NOISE["std"], DRIVING_DART_NOISE["fraction"]

    def expert(self, env_cfg: UrbanDrivingEnv, name: str = "shipped"):
        from ..experts.driving import DrivingExpert

        if name != "shipped":
            raise ValueError(f"urban_driving has one expert, the rule-based driver (shipped), not {name!r}.")
        return DrivingExpert()

    def evaluation_suites(self, env_cfg: UrbanDrivingEnv) -> dict[str, UrbanDrivingEnv]:
        """NoCrash-style: the same seeded routes at every traffic level."""
        return {level: replace(env_cfg, traffic=level) for level in TRAFFIC_LEVELS}

    def for_policy(self, env_cfg: UrbanDrivingEnv, policy_config) -> UrbanDrivingEnv:
        return replace(env_cfg, **observation_layout(policy_config))

    def episode_metrics(self, env, n_episodes: int) -> dict:
        routes = [r for sub in getattr(env, "envs", []) for r in getattr(sub.unwrapped, "route_log", [])]
        if len(routes) != n_episodes:
            raise RuntimeError(f"{len(routes)} route logs for {n_episodes} evaluated episodes.")
        return route_summary(routes)

    def suite_metric(self, summary: dict, key: str) -> float:
        """Red lights run per route is derived from the level's total, so summaries written before that
        metric existed tabulate the same way: success alone does not count them (as in NoCrash), and on
        this corridor a car that ignores every light can still finish."""
        if key == "red_lights_per_route":
            return summary["red_light_violations"] / summary["n_episodes"]
        return summary[key]

    def probe_targets(self, expert_state):
        """The ego speed (what a frame stack shows as motion) and the causes of the expert's speed: the
        state of the light ahead and the gap to the car ahead."""

        def column(feature: str):
            i = PRIVILEGED_FEATURES.index(feature)
            return expert_state[:, i : i + 1]

        return {
            "speed": column("speed"),
            "light_state": column("light_state"),
            "gap_ahead": column("leader_gap"),
        }

    def setting(self, env_cfg: UrbanDrivingEnv, suites: list[str]) -> tuple[str, str]:
        view = "top-down frames" if env_cfg.view == "top" else f"{env_cfg.view}-view frames"
        return super().setting(env_cfg, suites)[0], view


register_task(UrbanDrivingTask())
