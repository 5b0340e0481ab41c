"""The mujoco_pomdp env type: derived velocity layout, both POMDP modes, seeding, success, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from lerobot_primenet.envs import MujocoPOMDPEnv, make_mujoco_pomdp_env, velocity_indices

# (task, first velocity index, number of velocities): qpos minus the excluded x(/y) comes first.
LAYOUTS = [("Hopper-v5", 5, 6), ("HalfCheetah-v5", 8, 9), ("Ant-v5", 13, 14), ("Walker2d-v5", 8, 9)]


@pytest.mark.parametrize("task,first,count", LAYOUTS)
def test_velocity_indices_are_derived_from_the_qpos_qvel_layout(task, first, count):
    env = gym.make(task)
    np.testing.assert_array_equal(velocity_indices(env), np.arange(first, first + count))
    env.close()


def test_noisy_velocity_adds_noise_of_the_configured_std_to_velocities_only():
    env = make_mujoco_pomdp_env(
        "HalfCheetah-v5", pomdp="noisy_velocity", velocity_noise_std=0.2, render_mode=None
    )
    obs, info = env.reset(seed=0)
    diffs = []
    for _ in range(300):
        obs, _, _, _, info = env.step(env.action_space.sample())
        diffs.append(obs["agent_pos"] - info["true_observation"])
    diffs = np.array(diffs)
    velocity = env.velocity_idx
    positions = np.setdiff1d(np.arange(diffs.shape[1]), velocity)
    assert np.abs(diffs[:, positions]).max() < 1e-5
    assert 0.18 < diffs[:, velocity].std() < 0.22


def test_positions_only_removes_the_velocities():
    env = make_mujoco_pomdp_env("Hopper-v5", pomdp="positions_only", render_mode=None)
    obs, info = env.reset(seed=0)
    assert obs["agent_pos"].shape == (5,)
    np.testing.assert_array_equal(obs["agent_pos"], info["true_observation"][:5])
    assert env.observation_space["agent_pos"].shape == (5,)


def test_same_seed_same_noisy_observations():
    def rollout(seed):
        env = make_mujoco_pomdp_env("Hopper-v5", render_mode=None)
        obs, _ = env.reset(seed=seed)
        out = [obs["agent_pos"]]
        for _ in range(10):
            out.append(env.step(np.zeros(3))[0]["agent_pos"])
        return np.array(out)

    np.testing.assert_array_equal(rollout(1), rollout(1))
    assert not np.array_equal(rollout(1), rollout(2))


def test_success_means_reaching_the_time_limit_without_falling():
    env = make_mujoco_pomdp_env("Hopper-v5", episode_length=5, render_mode=None)
    env.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = env.step(np.zeros(3))
    assert truncated and not terminated and info["is_success"]

    env = make_mujoco_pomdp_env("Hopper-v5", render_mode=None)
    env.reset(seed=0)
    terminated = False
    while not terminated:  # full torque on every joint makes the hopper fall
        _, _, terminated, truncated, info = env.step(np.ones(3))
        assert not truncated
    assert not info["is_success"]


def test_rendering_is_sized_and_thinned():
    env = make_mujoco_pomdp_env("Hopper-v5", render_width=48, render_height=32, render_every=3)
    calls = []
    inner_render = env.env.render
    env.env.render = lambda: calls.append(1) or inner_render()
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(6):
        env.step(np.zeros(3))
        frames.append(env.render())
    assert frames[0].shape == (32, 48, 3)
    assert len(calls) == 3  # steps 0, 3 and 6
    off = make_mujoco_pomdp_env("Hopper-v5", render_every=0)
    off.reset(seed=0)
    assert off.render().shape == (16, 16, 3)


def test_env_config_reads_layout_and_fps_from_the_task():
    hopper = MujocoPOMDPEnv(task="Hopper-v5")
    assert hopper.fps == 125 and hopper.features["agent_pos"].shape == (11,)
    ant = MujocoPOMDPEnv(task="Ant-v5", pomdp="positions_only")
    assert ant.fps == 20 and ant.features["agent_pos"].shape == (13,) and ant.features["action"].shape == (8,)
    with_forces = MujocoPOMDPEnv(task="Ant-v5", pomdp="positions_only", contact_forces=True)
    assert with_forces.features["agent_pos"].shape == (91,)
    with pytest.raises(ValueError, match="Unknown `env.pomdp` 'blurry'"):
        MujocoPOMDPEnv(task="Hopper-v5", pomdp="blurry")
    with pytest.raises(ValueError, match="Cannot make MuJoCo task 'Hoper-v5'"):
        MujocoPOMDPEnv(task="Hoper-v5")


def test_lerobot_make_env_and_preprocess_observation():
    from lerobot.envs import make_env
    from lerobot.envs.utils import preprocess_observation

    envs = make_env(MujocoPOMDPEnv(task="Hopper-v5", episode_length=10, render_every=0), n_envs=2)
    vec = envs["mujoco_pomdp"][0]
    obs, _ = vec.reset(seed=[0, 1])
    batch = preprocess_observation(obs)
    assert batch["observation.state"].shape == (2, 11)
    assert vec.call("_max_episode_steps") == (10, 10)
    assert vec.call("task_description")[0] == "Hopper-v5 (noisy_velocity)"
    vec.close()


def test_the_27_dim_ant_of_experts_and_recordings_is_gymnasiums_ant_less_its_contact_forces():
    """Leaving the contact forces out of Ant-v5's observation changes nothing else: the experts' env
    (``include_cfrc_ext_in_observation=False``) and the recordings' POMDP env earn gymnasium's default
    Ant-v5 reward, step for step, on the same seed and actions, and end on the same step."""
    import gymnasium as gym
    import numpy as np

    from lerobot_primenet.envs.mujoco_pomdp import make_mujoco_pomdp_env

    reference = gym.make("Ant-v5")
    expert_env = gym.make("Ant-v5", include_cfrc_ext_in_observation=False)
    recording_env = make_mujoco_pomdp_env("Ant-v5", pomdp="noisy_velocity", render_mode=None)
    actions = np.random.default_rng(0).normal(0.0, 0.3, size=(60, 8)).clip(-1, 1)
    rollouts = []
    for env in (reference, expert_env, recording_env):
        first, _ = env.reset(seed=0)
        steps = [env.step(action)[1:3] for action in actions]
        rollouts.append((first, [reward for reward, _ in steps], [done for _, done in steps]))
        env.close()
    (full, rewards, ends), (expert_obs, expert_rewards, expert_ends), (recorded, recorded_rewards, _) = (
        rollouts
    )
    assert full.shape == (105,) and expert_obs.shape == (27,) and recorded["agent_pos"].shape == (27,)
    np.testing.assert_array_equal(expert_obs, full[:27])
    assert expert_rewards == rewards and recorded_rewards == rewards and expert_ends == ends
