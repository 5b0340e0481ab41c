"""``EnvConfig.create_envs`` for the plugin's env types, with finished sub-envs frozen.

LeRobot's rollout steps every env of a batch until the last one is done, and the base ``create_envs``
builds its vector env without LeRobot's :class:`~lerobot.envs.utils.FreezeAfterEpisodeEnd`, so a route
that ended in a collision keeps driving (autoreset into a fresh route, rendered every step) until the
batch's slowest route times out. Wrapped, a finished sub-env replays its terminal transition (reward 0)
until the rollout's next seeded reset. Success and the env types' own episode metrics are unchanged; a
return no longer takes in the first reward of the episode that followed it (LeRobot's rollout sums
rewards up to one step past an episode's done step, which unfrozen was already the next episode's).
"""

from __future__ import annotations

from functools import partial

import gymnasium as gym
from lerobot.envs.utils import freeze_after_episode_end


def make_one_env(env_cfg) -> gym.Env:
    """One env of ``env_cfg``. A module-level function, so an async vector env's worker that unpickles it
    imports this package, which registers the plugin's gymnasium ids there too."""
    return gym.make(env_cfg.gym_id, disable_env_checker=env_cfg.disable_env_checker, **env_cfg.gym_kwargs)


class FrozenFinishedEpisodes:
    """Mixin for an ``EnvConfig``: its ``create_envs`` (used by ``lerobot-eval`` and the sweep's
    evaluation) freezes each sub-env once its episode ends, until the rollout's next seeded reset."""

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        if n_envs < 1:
            raise ValueError(f"`n_envs` must be at least 1, got {n_envs}.")
        make_one = freeze_after_episode_end(partial(make_one_env, self))
        if use_async_envs and n_envs > 1:
            vector = gym.vector.AsyncVectorEnv(
                [make_one] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, context="forkserver"
            )
        else:
            vector = gym.vector.SyncVectorEnv(
                [make_one] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP
            )
        return {self.type: {0: vector}}
