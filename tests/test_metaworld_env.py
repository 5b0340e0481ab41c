"""The ``metaworld_small`` env type: LeRobot's MetaWorld tasks through ``make_env``, rendered small and
headless, with MuJoCo 4's wider weld data."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("metaworld")

from lerobot.envs.configs import MetaworldEnv  # noqa: E402
from lerobot.envs.factory import make_env  # noqa: E402
from lerobot.envs.utils import NEW_ROLLOUT_OPTION  # noqa: E402

from lerobot_primenet.envs import MetaworldSmallEnv  # noqa: E402
from lerobot_primenet.tasks import get_task  # noqa: E402


def _vector(task: str = "push-v3", n_envs: int = 1, **options):
    return make_env(MetaworldSmallEnv(task=task, **options), n_envs=n_envs)[task][0]


def test_builds_through_make_env_renders_its_size_and_steps_headless():
    vec = _vector(n_envs=2, image_size=24)
    try:
        obs, _ = vec.reset(seed=[0, 1])
        assert obs["pixels"].shape == (2, 24, 24, 3) and obs["pixels"].dtype == np.uint8
        assert obs["agent_pos"].shape == (2, 4)
        assert obs["pixels"].std() > 0  # a scene, not a blank frame
        obs, reward, terminated, truncated, info = vec.step(np.zeros((2, 4), dtype=np.float32))
        assert obs["pixels"].shape == (2, 24, 24, 3) and np.isfinite(reward).all()
        # each seed places the object anew
        assert not np.array_equal(
            vec.envs[0].unwrapped._env._get_obs(), vec.envs[1].unwrapped._env._get_obs()
        )
    finally:
        vec.close()


def test_features_are_the_stock_types_at_the_chosen_size():
    small, stock = MetaworldSmallEnv(image_size=32), MetaworldEnv(task="push-v3")
    assert small.features_map == stock.features_map
    assert small.features["pixels/top"].shape == (32, 32, 3)
    assert stock.features["pixels/top"].shape == (480, 480, 3)
    assert small.features["agent_pos"] == stock.features["agent_pos"]


@pytest.mark.parametrize("shadows,anti_aliasing,reflections", [(False, False, False), (True, True, True)])
def test_shadows_anti_aliasing_and_reflections_are_set_before_the_first_frame(
    shadows, anti_aliasing, reflections
):
    vec = _vector(image_size=16, shadows=shadows, anti_aliasing=anti_aliasing, reflections=reflections)
    try:
        vec.reset(seed=[0])
        model = vec.envs[0].unwrapped._env.model
        quality = model.vis.quality
        assert (quality.shadowsize > 0) == shadows and (quality.offsamples > 0) == anti_aliasing
        assert (model.mat_reflectance > 0).any() == reflections
    finally:
        vec.close()


@pytest.mark.parametrize("task", ["push-v3", "door-open-v3"])
def test_without_reflections_corner2_sees_the_same_frames(task):
    """No reflection shows in ``corner2``'s frames: turning reflections off saves
    a scene pass per frame and changes no pixel."""
    envs = [_vector(task, image_size=48, reflections=on) for on in (True, False)]
    try:
        frames = [vec.reset(seed=[3])[0]["pixels"] for vec in envs]
        assert np.array_equal(*frames)
        actions = np.random.default_rng(0).uniform(-1, 1, (8, 1, 4)).astype(np.float32)
        for action in actions:
            frames = [vec.step(action)[0]["pixels"] for vec in envs]
            assert np.array_equal(*frames)
    finally:
        for vec in envs:
            vec.close()


def test_the_scripted_policy_succeeds_on_three_seeded_push_episodes():
    vec = _vector(image_size=16)
    env = vec.envs[0].unwrapped
    try:
        for seed in range(3):
            vec.reset(seed=[seed], options={NEW_ROLLOUT_OPTION: True})  # as each rollout of lerobot-eval
            success = False
            for _ in range(200):
                action = np.clip(env.expert_policy.get_action(env._env._get_obs()), -1.0, 1.0)
                obs, _, terminated, _, info = vec.step(action[None].astype(np.float32))
                # the full state beside each observation is that observation's, the last one included
                np.testing.assert_allclose(info["true_observation"][0][:4], obs["agent_pos"][0], rtol=1e-6)
                if info["is_success"][0]:
                    success = True
                    break
            assert success, f"the scripted push policy did not succeed on seed {seed}"
        # the seeded episodes are logged with their length; the task reports their mean steps to success
        steps = [e["steps"] for e in env.episode_log]
        assert [e["is_success"] for e in env.episode_log] == [True] * 3 and all(0 < n < 200 for n in steps)
        metrics = get_task(MetaworldSmallEnv()).episode_metrics(vec, 3)
        assert metrics == {"steps_to_success": pytest.approx(np.mean(steps))}
    finally:
        vec.close()


def test_an_episode_is_cut_at_the_configured_length():
    vec = _vector(image_size=16, episode_length=5)
    try:
        assert vec.call("_max_episode_steps") == (5,)  # the length lerobot-eval's rollout runs
        vec.reset(seed=[0])
        truncated = [vec.step(np.zeros((1, 4), dtype=np.float32))[3][0] for _ in range(5)]
        assert truncated == [False] * 4 + [True]
        assert vec.envs[0].unwrapped.episode_log == [{"is_success": False, "steps": 5}]
    finally:
        vec.close()


def test_bad_settings_are_clear_errors():
    with pytest.raises(ValueError, match="image_size"):
        MetaworldSmallEnv(image_size=4)
    with pytest.raises(ValueError, match="episode_length"):
        MetaworldSmallEnv(episode_length=501)  # MetaWorld's tasks stop at 500
    with pytest.raises(ValueError, match="Unknown MetaWorld task"):
        make_env(MetaworldSmallEnv(task="push-v9"), n_envs=1)


def test_the_scripted_expert_records_a_lerobot_dataset_with_image_state_and_full_state(tmp_path):
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.datasets.recording import expert_actor

    env_cfg = MetaworldSmallEnv(task="push-v3", image_size=16)
    expert = get_task(env_cfg).expert(env_cfg)
    dataset = record_dataset(
        env_cfg, expert_actor(expert), "local/push", tmp_path / "push", 120, seed=0, actor_name="scripted"
    )
    assert dataset.num_frames == 120 and dataset.num_episodes >= 2  # push succeeds in well under 120 steps
    sample = dataset[0]
    assert sample["observation.image"].shape == (3, 16, 16)
    assert sample["observation.state"].shape == (4,) and sample["expert.state"].shape == (39,)
    # the hand state a policy sees is the first 4 entries of the full state the expert reads, every frame
    frames = dataset.hf_dataset.select_columns(["observation.state", "expert.state"]).with_format("numpy")[:]
    np.testing.assert_allclose(frames["observation.state"], frames["expert.state"][:, :4], rtol=1e-6)
    assert float(sample["action"].abs().max()) <= 1.0
    with pytest.raises(ValueError, match="one MetaWorld task"):
        get_task(env_cfg).recording(MetaworldSmallEnv(task="easy"))


def test_the_perception_probe_predicts_the_hand_velocity_object_and_goal(tmp_path):
    from lerobot_primenet.bench.perception_probe import ProbeConfig, run_probe
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.datasets.recording import expert_actor

    env_cfg = MetaworldSmallEnv(task="push-v3", image_size=32)
    expert = get_task(env_cfg).expert(env_cfg)
    record_dataset(env_cfg, expert_actor(expert), "local/push", tmp_path / "push", 240, seed=0)
    cfg = ProbeConfig(dataset_root=str(tmp_path / "push"), repo_id="local/push", history=2, steps=3)
    cfg.encoder_channels = [8, 8]
    result = run_probe(cfg)
    assert result["env_type"] == "metaworld_small" and result["shortcuts"] == [
        "hand_velocity",
        "previous_action",
    ]
    for scores in result["r2"].values():
        assert list(scores) == ["hand_velocity", "previous_action", "object_position", "goal_position"]
        assert all(0.0 <= v <= 1.0 for v in scores.values())


def test_a_sweep_benchmark_names_the_task_its_length_and_the_image_size():
    from lerobot_primenet.bench.config import Benchmark

    bench = Benchmark(
        name="push", env="metaworld_small", task="push-v3", episode_length=200, env_options={"image_size": 48}
    )
    env_cfg = bench.env_config()
    assert isinstance(env_cfg, MetaworldSmallEnv)
    assert (env_cfg.task, env_cfg.episode_length, env_cfg.image_size) == ("push-v3", 200, 48)
    assert bench.suite_names() == ["push-v3"]  # its table reports success per task


def test_an_evaluation_takes_one_task_and_names_a_group_as_the_error():
    from lerobot_primenet.bench.evaluate import single_vector_env

    single_vector_env(MetaworldSmallEnv(task="push-v3"), 1).close()
    with pytest.raises(ValueError, match="builds 2"):
        single_vector_env(MetaworldSmallEnv(task="push-v3,reach-v3"), 1)
