"""The plugin env types' vector envs: a finished sub-env is frozen (LeRobot's FreezeAfterEpisodeEnd), so an
evaluation neither simulates routes nobody scores nor counts the next episode's first reward."""

from __future__ import annotations

import numpy as np
import pytest
from lerobot.envs import EnvConfig, make_env
from lerobot.envs.utils import NEW_ROLLOUT_OPTION, FreezeAfterEpisodeEnd

from lerobot_primenet.envs import MujocoPOMDPEnv
from lerobot_primenet.tasks import TASKS


def first_vector_env(envs: dict):
    """The first task's vector env of ``create_envs``' {suite: {task: env}} (a MetaWorld suite is a task
    group, the other env types' their type)."""
    return next(iter(envs.values()))[0]


@pytest.mark.parametrize("env_type", sorted(TASKS))
def test_every_plugin_env_type_builds_frozen_sub_envs(env_type):
    env_cfg = EnvConfig.get_choice_class(env_type)()
    vec = first_vector_env(make_env(env_cfg, n_envs=2))
    try:
        assert all(isinstance(env, FreezeAfterEpisodeEnd) for env in vec.envs)
    finally:
        vec.close()
    with pytest.raises(ValueError, match="`n_envs` must be at least 1"):
        env_cfg.create_envs(n_envs=0)


def test_a_finished_sub_env_replays_its_end_with_no_reward_until_the_next_rollout():
    vec = make_env(MujocoPOMDPEnv(task="Hopper-v5", render_every=0), n_envs=2)["mujoco_pomdp"][0]
    vec.reset(seed=[3, 4], options={NEW_ROLLOUT_OPTION: True})
    actions = np.zeros((2, 3), dtype=np.float32)
    actions[0] = 1.0  # full torque on every joint: the first hopper falls within a few dozen steps
    for _ in range(200):
        obs, reward, terminated, truncated, _ = vec.step(actions)
        if terminated[0]:
            break
    assert terminated[0] and not (terminated[1] or truncated[1])
    end = obs["agent_pos"][0].copy()
    for _ in range(3):
        obs, reward, terminated, _, _ = vec.step(actions)
        assert reward[0] == 0.0 and terminated[0]
        np.testing.assert_array_equal(obs["agent_pos"][0], end)
        assert reward[1] > 0.0  # the other hopper goes on
    obs, _ = vec.reset(seed=[3, 4], options={NEW_ROLLOUT_OPTION: True})
    fresh = make_env(MujocoPOMDPEnv(task="Hopper-v5", render_every=0), n_envs=1)["mujoco_pomdp"][0]
    np.testing.assert_array_equal(obs["agent_pos"][0], fresh.reset(seed=[3])[0]["agent_pos"][0])
    vec.close()
    fresh.close()


@pytest.mark.parametrize("env_type", sorted(TASKS))
def test_async_workers_build_the_plugin_env_types(env_type):
    """lerobot-train evaluates in an AsyncVectorEnv: its fresh worker processes find the plugin's gym ids."""
    env_cfg = EnvConfig.get_choice_class(env_type)()
    vec = first_vector_env(env_cfg.create_envs(n_envs=2, use_async_envs=True))
    try:
        vec.reset(seed=[0, 1], options={NEW_ROLLOUT_OPTION: True})
        _, reward, _, _, _ = vec.step(vec.action_space.sample())
        assert reward.shape == (2,)
    finally:
        vec.close()
