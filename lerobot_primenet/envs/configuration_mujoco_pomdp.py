"""LeRobot env type ``mujoco_pomdp``: ``--env.type=mujoco_pomdp --env.task=Hopper-v5``.

Works for any gymnasium MuJoCo locomotion task: the observation/action sizes and the control rate
(``fps`` = 1/dt) are read from the task itself when the config is built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from .mujoco_pomdp import (
    GYM_ID,
    OBSERVATION_KEYS,
    POMDP_MODES,
    fps_of,
    make_mujoco_pomdp_env,
)
from .vector_envs import FrozenFinishedEpisodes


@cache
def task_layout(
    task: str, pomdp: str, contact_forces: bool = False, frame_skip: int | None = None
) -> tuple[int, int, int, int]:
    """(observation dim, action dim, fps, time limit) of a task in a POMDP mode; built once per process."""
    env = make_mujoco_pomdp_env(
        task, pomdp=pomdp, render_mode=None, contact_forces=contact_forces, frame_skip=frame_skip
    )
    try:
        return (
            env.observation_space["agent_pos"].shape[0],
            env.action_space.shape[0],
            fps_of(env),
            env.time_limit,
        )
    finally:
        env.close()


@EnvConfig.register_subclass("mujoco_pomdp")
@dataclass
class MujocoPOMDPEnv(FrozenFinishedEpisodes, EnvConfig):
    """A gymnasium MuJoCo task with partial observability (see :mod:`lerobot_primenet.envs.mujoco_pomdp`).

    Attributes:
        task: gymnasium id of the MuJoCo task, e.g. ``Hopper-v5``, ``HalfCheetah-v5``, ``Ant-v5``.
        pomdp: ``noisy_velocity`` (the paper), ``positions_only`` (velocities removed) or ``full``.
        velocity_noise_std: sigma of the Gaussian noise on joint velocities in ``noisy_velocity`` mode.
        episode_length: time limit in steps; None keeps the task's own (1000 for locomotion).
        render_width / render_height: size of the frames ``lerobot-eval`` writes to its videos.
        observation_keys: env keys the observation is exposed under: "agent_pos" (-> observation.state,
            the default) and/or "environment_state" (-> observation.environment_state, for stock ACT /
            Diffusion on state-only data). Datasets recorded with the same keys match.
        contact_forces: keep the external contact forces in the observation of tasks that have them
            (Ant: 105 dims with, 27 without); off by default, as in the gym tasks of the paper's time.
        frame_skip: simulation steps per action; None keeps the task's (Hopper 4, HalfCheetah / Ant 5).
            Another value rescales the time limit and the rewards so returns stay comparable.
        render_every: draw every n-th step only (MuJoCo software rendering is ~10 frames/s here, which
            at every step would cost ~15x the env + policy step); 0 disables rendering (black frames).
            The default 25 keeps the videos (5 frames/s on Hopper) at a fraction of the eval time.
    """

    task: str | None = "Hopper-v5"
    pomdp: str = "noisy_velocity"
    velocity_noise_std: float = 0.2
    episode_length: int | None = None
    render_width: int = 128
    render_height: int = 128
    render_every: int = 25
    observation_keys: list[str] = field(default_factory=lambda: ["agent_pos"])
    contact_forces: bool = False
    frame_skip: int | None = None
    fps: int = 0  # filled in from the task (1/dt); any value given is checked against it
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE, "environment_state": OBS_ENV_STATE}
    )

    def __post_init__(self) -> None:
        if self.pomdp not in POMDP_MODES:
            raise ValueError(f"Unknown `env.pomdp` {self.pomdp!r}; choose one of {list(POMDP_MODES)}.")
        if not self.task:
            raise ValueError("`env.task` must name a gymnasium MuJoCo task, e.g. Hopper-v5.")
        obs_dim, action_dim, fps, _ = task_layout(self.task, self.pomdp, self.contact_forces, self.frame_skip)
        if self.fps and self.fps != fps:
            raise ValueError(f"`env.fps`={self.fps} does not match {self.task}'s control rate 1/dt = {fps}.")
        self.fps = fps
        unknown = set(self.observation_keys) - set(OBSERVATION_KEYS)
        if unknown or not self.observation_keys:
            raise ValueError(
                f"`env.observation_keys` must be a non-empty subset of {list(OBSERVATION_KEYS)}."
            )
        kinds = {"agent_pos": FeatureType.STATE, "environment_state": FeatureType.ENV}
        self.features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,))}
        for key in self.observation_keys:
            self.features[key] = PolicyFeature(type=kinds[key], shape=(obs_dim,))

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        return {
            "task": self.task,
            "pomdp": self.pomdp,
            "velocity_noise_std": self.velocity_noise_std,
            "episode_length": self.episode_length,
            "render_width": self.render_width,
            "render_height": self.render_height,
            "render_every": self.render_every,
            "observation_keys": tuple(self.observation_keys),
            "contact_forces": self.contact_forces,
            "frame_skip": self.frame_skip,
        }

    @property
    def max_episode_steps(self) -> int:
        return (
            self.episode_length or task_layout(self.task, self.pomdp, self.contact_forces, self.frame_skip)[3]
        )
