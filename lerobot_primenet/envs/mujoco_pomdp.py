"""Partially observed MuJoCo locomotion (the paper's MuJoCo setting) for any gymnasium MuJoCo task.

Two POMDP modes, both of which hide the agent's exact velocity so that a history-based learner has a
reason to look at (and copy from) past frames:

* ``noisy_velocity`` -- the paper (section 4.3): Gaussian noise N(0, sigma^2), sigma = 0.2, added to the
  joint velocities at every step;
* ``positions_only`` -- velocities removed, as in the FCA authors' code and in PALR.
* ``full`` -- no change (fully observed; for expert training and sanity checks).

Which observation entries are joint velocities is *derived* from the task, not hard-coded: we set a
state whose qvel entries have distinct values and look up where they appear in ``_get_obs()``.

Two task options change the simulation itself:

* ``contact_forces`` (default False) keeps the external contact forces (``cfrc_ext``) in the observation
  of tasks that have them (Ant-v5: 78 of its 105 dims). Off gives Ant's 27-dim observation, as in the
  gym v2/v3 tasks of the paper's time, where those entries were all zeros under MuJoCo >= 2.0.
* ``frame_skip`` (default: the task's own, 4 for Hopper, 5 for HalfCheetah and Ant) sets the control
  rate; the time limit is scaled by ``default / frame_skip`` (the same simulated duration) and every
  reward by ``frame_skip / default`` (comparable returns), as the FCA authors' MuJoCo code does.

The observation is exposed as ``{"agent_pos": ...}`` so that LeRobot's ``preprocess_observation``
turns it into ``observation.state``; ``observation_keys=("environment_state",)`` (or both) exposes the
same vector as ``observation.environment_state`` instead (or as well), for stock LeRobot policies that
insist on an environment state (ACT without cameras, Diffusion). ``info["true_observation"]`` always holds the clean, fully observed
vector (for a privileged expert, e.g. DAgger labels), and ``info["is_success"]`` is True when the
episode ran to its time limit without the robot falling (termination).
"""

from __future__ import annotations

import os

# Headless software rendering; must be chosen before mujoco is imported anywhere.
os.environ.setdefault("MUJOCO_GL", "egl")

import inspect  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium.envs.registration import load_env_creator  # noqa: E402

POMDP_MODES = ("noisy_velocity", "positions_only", "full")
# env observation key -> LeRobot feature key (what lerobot.envs.utils.preprocess_observation maps it to)
OBSERVATION_KEYS = {"agent_pos": "observation.state", "environment_state": "observation.environment_state"}
GYM_ID = "lerobot_primenet/MujocoPOMDP-v0"
CONTACT_FORCES_KWARG = "include_cfrc_ext_in_observation"


def task_defaults(task: str) -> dict:
    """The keyword defaults of a registered task's env class (e.g. ``frame_skip``), read without making it."""
    try:
        spec = gym.spec(task)
    except gym.error.Error as e:
        raise ValueError(f"Cannot make MuJoCo task {task!r}: {e}") from e
    creator = load_env_creator(spec.entry_point) if isinstance(spec.entry_point, str) else spec.entry_point
    params = inspect.signature(creator).parameters
    defaults = {k: p.default for k, p in params.items() if p.default is not inspect.Parameter.empty}
    return {**defaults, **spec.kwargs}


def task_kwargs(task: str, contact_forces: bool = False, frame_skip: int | None = None) -> tuple[dict, float]:
    """(``gym.make`` keyword arguments, control-rate ratio default_frame_skip / frame_skip) for the options."""
    defaults = task_defaults(task)
    kwargs: dict = {}
    if CONTACT_FORCES_KWARG in defaults:
        kwargs[CONTACT_FORCES_KWARG] = bool(contact_forces)
    elif contact_forces:
        raise ValueError(f"{task} has no contact forces in its observation; `contact_forces` must be False.")
    ratio = 1.0
    if frame_skip is not None:
        if "frame_skip" not in defaults:
            raise ValueError(f"{task} has no `frame_skip` option.")
        if frame_skip < 1:
            raise ValueError(f"`frame_skip` must be >= 1, got {frame_skip}.")
        kwargs["frame_skip"] = int(frame_skip)
        ratio = defaults["frame_skip"] / frame_skip
    return kwargs, ratio


def velocity_indices(env: gym.Env, seed: int = 0) -> np.ndarray:
    """Indices of the observation entries that are joint velocities (qvel), derived from the task.

    Sets qvel to distinct small values (inside the clipping range some tasks apply) with qpos left as
    reset, and finds each value in the task's observation. Works for every gymnasium ``MujocoEnv``.
    """
    base = env.unwrapped
    if not hasattr(base, "set_state") or not hasattr(base, "_get_obs"):
        raise TypeError(
            f"{env.spec.id if env.spec else env} is not a gymnasium MuJoCo env (no set_state/_get_obs)."
        )
    base.reset(seed=seed)
    qpos = base.data.qpos.copy()
    qvel = 0.1234 + 0.0173 * np.arange(base.model.nv)
    base.set_state(qpos, qvel)
    obs = np.asarray(base._get_obs(), dtype=np.float64)
    found = []
    for value in qvel:
        hits = np.flatnonzero(np.isclose(obs, value, rtol=0.0, atol=1e-9))
        if len(hits) > 1:
            raise RuntimeError(
                f"qvel value {value} appears {len(hits)} times in the observation; cannot tell."
            )
        found.extend(hits.tolist())
    base.reset(seed=seed)
    return np.array(sorted(found), dtype=np.int64)


class MujocoPOMDPWrapper(gym.Wrapper):
    """Applies a POMDP mode to a MuJoCo task and exposes LeRobot-style dict observations.

    Rendering is made cheap because ``lerobot-eval`` renders every step of up to 10 episodes and MuJoCo
    software rendering is slow: frames are ``render_width`` x ``render_height`` and only every
    ``render_every``-th step is drawn (the last frame is repeated in between); ``render_every=0`` never
    calls MuJoCo's renderer and returns a tiny black frame.
    """

    def __init__(
        self,
        env: gym.Env,
        pomdp: str = "noisy_velocity",
        velocity_noise_std: float = 0.2,
        render_every: int = 25,
        observation_keys: tuple[str, ...] = ("agent_pos",),
        reward_scale: float = 1.0,
    ):
        super().__init__(env)
        unknown = set(observation_keys) - set(OBSERVATION_KEYS)
        if unknown or not observation_keys:
            raise ValueError(
                f"observation_keys must be a non-empty subset of {list(OBSERVATION_KEYS)}, got {observation_keys}."
            )
        self.observation_keys = tuple(observation_keys)
        if pomdp not in POMDP_MODES:
            raise ValueError(f"Unknown POMDP mode {pomdp!r}; choose one of {list(POMDP_MODES)}.")
        if velocity_noise_std < 0:
            raise ValueError(f"velocity_noise_std must be >= 0, got {velocity_noise_std}.")
        if render_every < 0:
            raise ValueError(f"render_every must be >= 0, got {render_every}.")
        self.pomdp = pomdp
        self.reward_scale = float(reward_scale)
        self.velocity_noise_std = float(velocity_noise_std)
        self.render_every = int(render_every)
        # Read now: gym.make of our own id later overwrites the base env's spec with its own.
        self.task_id = env.spec.id if env.spec else type(env.unwrapped).__name__
        self.time_limit = int(env.spec.max_episode_steps) if env.spec and env.spec.max_episode_steps else 1000
        self.velocity_idx = velocity_indices(env)
        full_dim = env.observation_space.shape[0]
        self.kept_idx = (
            np.setdiff1d(np.arange(full_dim), self.velocity_idx)
            if pomdp == "positions_only"
            else np.arange(full_dim)
        )
        box = gym.spaces.Box(-np.inf, np.inf, shape=(len(self.kept_idx),), dtype=np.float32)
        self.observation_space = gym.spaces.Dict({key: box for key in self.observation_keys})
        self.metadata = {**env.metadata, "render_fps": fps_of(env)}
        self._noise_rng = np.random.default_rng()
        self._steps = 0
        self._last_frame: np.ndarray | None = None

    # --- observation ---------------------------------------------------------------------------------
    def observe(self, true_obs: np.ndarray) -> np.ndarray:
        """Map a clean observation to what the agent sees in this POMDP mode (float32)."""
        obs = np.asarray(true_obs, dtype=np.float64).copy()
        if self.pomdp == "noisy_velocity" and self.velocity_noise_std > 0:
            obs[self.velocity_idx] += self._noise_rng.normal(
                0.0, self.velocity_noise_std, len(self.velocity_idx)
            )
        return obs[self.kept_idx].astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        true_obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._noise_rng = np.random.default_rng(seed + 1)  # independent of the env's own RNG stream
        self._steps = 0
        self._last_frame = None
        info = {**info, "true_observation": np.asarray(true_obs, dtype=np.float32), "is_success": False}
        return self.as_dict(self.observe(true_obs)), info

    def step(self, action):
        true_obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        info = {
            **info,
            "true_observation": np.asarray(true_obs, dtype=np.float32),
            "is_success": bool(truncated and not terminated),
        }
        reward = self.reward_scale * float(reward)
        return self.as_dict(self.observe(true_obs)), reward, terminated, truncated, info

    def as_dict(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {key: observation for key in self.observation_keys}

    # --- rendering -----------------------------------------------------------------------------------
    def render(self):
        if self.render_every == 0:
            return np.zeros((16, 16, 3), dtype=np.uint8)
        if self._last_frame is None or self._steps % self.render_every == 0:
            self._last_frame = self.env.render()
        return self._last_frame

    # LeRobot's eval asks the (vector) env for these; a missing one kills an AsyncVectorEnv worker.
    @property
    def task_description(self) -> str:
        return f"{self.task_id} ({self.pomdp})"

    @property
    def task(self) -> str:
        return self.task_description

    @property
    def _max_episode_steps(self) -> int:
        return self.time_limit


def fps_of(env: gym.Env) -> int:
    """Control frequency 1/dt of a MuJoCo task, rounded to the integer LeRobot datasets need."""
    return max(1, round(1.0 / env.unwrapped.dt))


def make_mujoco_pomdp_env(
    task: str = "Hopper-v5",
    pomdp: str = "noisy_velocity",
    velocity_noise_std: float = 0.2,
    episode_length: int | None = None,
    render_mode: str | None = "rgb_array",
    render_width: int = 128,
    render_height: int = 128,
    render_every: int = 25,
    observation_keys: tuple[str, ...] = ("agent_pos",),
    contact_forces: bool = False,
    frame_skip: int | None = None,
) -> MujocoPOMDPWrapper:
    """Build ``task`` (any gymnasium MuJoCo id, e.g. ``Hopper-v5``) wrapped in the chosen POMDP mode.

    ``episode_length`` overrides the task's time limit (None keeps it, scaled by the control-rate ratio
    when ``frame_skip`` is set). It is not called ``max_episode_steps`` because ``gym.make`` would take
    that for itself and wrap us in a TimeLimit.
    """
    kwargs, ratio = task_kwargs(task, contact_forces, frame_skip)
    if render_mode is not None:
        kwargs.update(render_mode=render_mode, width=render_width, height=render_height)
    if episode_length is None and frame_skip is not None:
        episode_length = round((gym.spec(task).max_episode_steps or 1000) * ratio)
    try:
        env = gym.make(task, max_episode_steps=episode_length, disable_env_checker=True, **kwargs)
    except gym.error.Error as e:
        raise ValueError(f"Cannot make MuJoCo task {task!r}: {e}") from e
    return MujocoPOMDPWrapper(
        env,
        pomdp=pomdp,
        velocity_noise_std=velocity_noise_std,
        render_every=render_every,
        observation_keys=tuple(observation_keys),
        reward_scale=1.0 / ratio,
    )
