"""LeRobot env type ``metaworld_small``: ``--env.type=metaworld_small --env.task=push-v3 --env.image_size=64``.

LeRobot's own ``metaworld`` env type (same tasks, task groups, features, ``features_map`` and processors)
with frames of ``image_size`` pixels a side and the renderer's shadows, anti-aliasing and reflections off by
default
(:mod:`lerobot_primenet.envs.metaworld_small`). A checkpoint trained on stock ``--env.type=metaworld``
frames evaluates here when ``image_size`` matches its input. Rendering is headless: ``MUJOCO_GL``
defaults to ``egl`` (:mod:`lerobot_primenet.envs.mujoco_pomdp`, imported with this package). Needs the
``metaworld`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs import EnvConfig
from lerobot.envs.configs import MetaworldEnv
from lerobot.envs.utils import freeze_after_episode_end

MAX_EPISODE_LENGTH = 500  # MetaWorld's max_path_length: its tasks cannot step further
IMAGE_KEYS = ("pixels/top", "top")  # the image feature of obs_type pixels_agent_pos / pixels
GYM_ID = "lerobot_primenet/MetaworldSmall-v0"  # one env of one task (the recorder's); built lazily


@EnvConfig.register_subclass("metaworld_small")
@dataclass
class MetaworldSmallEnv(MetaworldEnv):
    """LeRobot's MetaWorld env type at a chosen image size.

    Attributes:
        task: a MetaWorld v3 task (``push-v3``), a difficulty group (``easy``), or a comma-separated list.
        image_size: side of the square frames [px] (LeRobot's stock type: 480).
        shadows: draw the shadow map (off: faster, and no cast shadow to read the scene from).
        anti_aliasing: offscreen multisampling (off: faster; edges are a pixel sharp).
        reflections: the materials' mirror reflections (off: a frame costs one scene pass instead of two;
            ``corner2``'s frames of push, pick-place and door-open are the same without them).
        episode_length: steps before an episode is cut short, at most MetaWorld's 500 (the length LeRobot's
            stock type always runs, whatever its ``episode_length`` says).
    """

    task: str = "push-v3"
    episode_length: int = MAX_EPISODE_LENGTH
    image_size: int = 64
    shadows: bool = False
    anti_aliasing: bool = False
    reflections: bool = False

    def __post_init__(self):
        if self.image_size < 8:
            raise ValueError(f"`env.image_size` must be at least 8 pixels, got {self.image_size}.")
        if not 1 <= self.episode_length <= MAX_EPISODE_LENGTH:
            raise ValueError(
                f"`env.episode_length` must be in [1, {MAX_EPISODE_LENGTH}] (MetaWorld's limit), got "
                f"{self.episode_length}."
            )
        super().__post_init__()
        for key in IMAGE_KEYS:
            if key in self.features:
                self.features[key] = PolicyFeature(
                    type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3)
                )

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        """One env's options; ``gym.make(gym_id, **gym_kwargs)`` builds it (``task`` a single task)."""
        return {
            "task": self.task,
            "obs_type": self.obs_type,
            "image_size": self.image_size,
            "episode_length": self.episode_length,
            "shadows": self.shadows,
            "anti_aliasing": self.anti_aliasing,
            "reflections": self.reflections,
        }

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        """``{task group: {task index: vector env}}`` as LeRobot's ``metaworld`` type builds it, of
        :class:`~lerobot_primenet.envs.metaworld_small.SmallMetaworldEnv`; as the plugin's other env types,
        a finished sub-env is frozen until the rollout's next seeded reset (:mod:`.vector_envs`)."""
        from lerobot.envs.metaworld import DIFFICULTY_TO_TASKS, TASK_DESCRIPTIONS

        from .metaworld_small import SmallMetaworldEnv

        if n_envs < 1:
            raise ValueError(f"`n_envs` must be at least 1, got {n_envs}.")
        groups = [t.strip() for t in (self.task or "").split(",") if t.strip()]
        if not groups:
            raise ValueError("`env.task` must name a MetaWorld task (e.g. push-v3) or difficulty group.")
        if use_async_envs and n_envs > 1:  # fresh workers import the plugin, which registers its gym ids
            vector = partial(gym.vector.AsyncVectorEnv, context="forkserver")
        else:
            vector = gym.vector.SyncVectorEnv
        out: dict[str, dict[int, gym.vector.VectorEnv]] = {}
        for group in groups:
            tasks = DIFFICULTY_TO_TASKS.get(group, [group])
            unknown = [t for t in tasks if t.removeprefix("metaworld-") not in TASK_DESCRIPTIONS]
            if unknown:
                raise ValueError(
                    f"Unknown MetaWorld task(s) {unknown}; e.g. push-v3, pick-place-v3, door-open-v3, or a "
                    f"group of {sorted(DIFFICULTY_TO_TASKS)}."
                )
            options = {k: v for k, v in self.gym_kwargs.items() if k != "task"}
            out[group] = {
                i: vector(
                    [freeze_after_episode_end(partial(SmallMetaworldEnv, task=task, **options))] * n_envs
                )
                for i, task in enumerate(tasks)
            }
        return out
