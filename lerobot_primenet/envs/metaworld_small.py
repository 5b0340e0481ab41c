"""LeRobot's MetaWorld env, rendered small: the same tasks, observation and success signal, at a chosen
image size without shadows, anti-aliasing or reflections (the settings that make the stock 480x480 frames
slow on a CPU).

:class:`SmallMetaworldEnv` is ``lerobot.envs.metaworld.MetaworldEnv`` where the MetaWorld env it builds
renders ``image_size`` x ``image_size`` frames (LeRobot's builds MetaWorld's default 480x480 and only sizes
its observation space from its arguments), with the shadow map, the offscreen multisampling and the
materials' reflectance (MuJoCo renders the whole scene a second time for a reflecting plane) turned off
before the first frame is drawn. It adds what the plugin's tools read: MetaWorld's full state as
``info["true_observation"]`` and a log of the seeded episodes (success, steps). Everything else (camera
``corner2`` and its flip, seeded object positions, ``is_success``, the reset after a finished episode) is
LeRobot's.

MetaWorld 3.0.0 writes 11 numbers into each weld constraint's ``eq_data`` at construction; MuJoCo 4 has
12 per constraint (``mjNEQDATA``), so every task fails when it is built there. On such a MuJoCo,
importing this module replaces MetaWorld's weld reset by :func:`reset_mocap_welds`, which writes those 11
into the first 11 entries and leaves the rest as compiled: the constraint MetaWorld sets on MuJoCo 3.

Imports metaworld (the ``metaworld`` extra); the env type's config imports this module only when it builds
envs.
"""

from __future__ import annotations

import metaworld
import mujoco
import numpy as np
from lerobot.envs.metaworld import MetaworldEnv
from metaworld.sawyer_xyz_env import SawyerMocapBase

# MetaWorld 3.0.0's mocap weld: anchor, relative position, relative quaternion (-1, 0, 0, 0), torque scale
METAWORLD_WELD = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 5.0])


def reset_mocap_welds(env) -> None:
    """MetaWorld's ``SawyerMocapBase.reset_mocap_welds`` for any ``eq_data`` width (MuJoCo 3: 11, 4: 12)."""
    model = env.model
    if model.nmocap > 0 and model.eq_data is not None:
        for i in range(model.eq_data.shape[0]):
            if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
                model.eq_data[i, : len(METAWORLD_WELD)] = METAWORLD_WELD


# MetaWorld's own method fails (an 11-number array into a wider row) only where MuJoCo has more than 11
# entries per constraint; there, and only there, it is replaced, for every MetaWorld env of the process
# (its MT1 benchmark builds each task class while it samples the tasks)
if mujoco.mjNEQDATA > len(METAWORLD_WELD):
    SawyerMocapBase.reset_mocap_welds = reset_mocap_welds


def make_metaworld_task(
    name: str,
    image_size: int,
    camera_name: str,
    shadows: bool,
    anti_aliasing: bool,
    reflections: bool = False,
):
    """MetaWorld's MT1 task ``name`` as LeRobot builds it, rendering ``image_size`` square frames."""
    mt1 = metaworld.MT1(name, seed=42)
    env = mt1.train_classes[name](
        render_mode="rgb_array", camera_name=camera_name, width=image_size, height=image_size
    )
    env.set_task(mt1.train_tasks[0])
    # read when the renderer's context is made, at the first frame
    if not shadows:
        env.model.vis.quality.shadowsize = 0
    if not anti_aliasing:
        env.model.vis.quality.offsamples = 0
    if not reflections:  # a visual property only: the physics never reads it
        env.model.mat_reflectance[:] = 0.0
    if camera_name == "corner2":  # LeRobot's view of the table
        env.model.cam_pos[2] = [0.75, 0.075, 0.7]
    env.reset()
    env._freeze_rand_vec = False  # a new object and goal position at every reset
    env.seeded_rand_vec = True  # drawn from the reset's seed
    return env


class SmallMetaworldEnv(MetaworldEnv):
    """LeRobot's ``MetaworldEnv`` rendering ``image_size`` square frames (see the module docstring)."""

    def __init__(
        self,
        task: str,
        image_size: int = 64,
        episode_length: int = 500,
        shadows: bool = False,
        anti_aliasing: bool = False,
        reflections: bool = False,
        camera_name: str = "corner2",
        obs_type: str = "pixels_agent_pos",
        render_mode: str = "rgb_array",
    ):
        super().__init__(
            task,
            camera_name=camera_name,
            obs_type=obs_type,
            render_mode=render_mode,
            observation_width=image_size,
            observation_height=image_size,
            visualization_width=image_size,
            visualization_height=image_size,
        )
        self.image_size, self.shadows, self.anti_aliasing = image_size, shadows, anti_aliasing
        self.reflections = reflections
        self._max_episode_steps = episode_length  # lerobot-eval's rollout length; step() truncates there
        # (success, steps) of every episode started by a *seeded* reset, as LeRobot's evaluation starts the
        # episodes it counts (the reset the base class does after an episode ends is not seeded)
        self.episode_log: list[dict] = []
        self._logging, self._steps = False, 0

    def _ensure_env(self) -> None:
        if self._env is None:
            self._env = make_metaworld_task(
                self._env_name,
                self.image_size,
                self.camera_name,
                self.shadows,
                self.anti_aliasing,
                self.reflections,
            )

    # MetaWorld's full state (hand, gripper, object and goal positions; what its scripted policies read)
    # goes in info["true_observation"], as the plugin's other env types give their privileged state. The
    # base class formats every raw observation it gets, also that of the reset it does inside a step that
    # ends an episode, so the state of a call's observation is the first one formatted during that call.
    def _format_raw_obs(self, raw_obs: np.ndarray):
        self._formatted.append(raw_obs)
        return super()._format_raw_obs(raw_obs)

    def reset(self, seed: int | None = None, **kwargs):
        self._logging, self._steps = seed is not None, 0
        self._formatted = formatted = []
        observation, info = super().reset(seed=seed, **kwargs)
        return observation, {**info, "true_observation": np.asarray(formatted[0], dtype=np.float32)}

    def step(self, action: np.ndarray):
        self._formatted = formatted = []  # a reset inside the step starts a list of its own
        logging, self._steps = self._logging, self._steps + 1
        steps = self._steps
        observation, reward, terminated, truncated, info = super().step(action)
        truncated = truncated or (steps >= self._max_episode_steps and not terminated)
        info["true_observation"] = np.asarray(formatted[0], dtype=np.float32)
        if logging and (terminated or truncated):
            self.episode_log.append({"is_success": bool(info["is_success"]), "steps": steps})
            self._logging = False
        return observation, reward, terminated, truncated, info


def make_metaworld_small_env(task: str, render_mode: str | None = None, **options) -> SmallMetaworldEnv:
    """The gym id's entry point: one :class:`SmallMetaworldEnv` (it always renders its observation)."""
    return SmallMetaworldEnv(task, **options)
