"""The demonstration recorder writes LeRobotDataset v3 that loads with history, deterministically."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lerobot_primenet.datasets import expert_actor, read_recording_info, record_dataset
from lerobot_primenet.envs import MujocoPOMDPEnv


def files(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_recording_loads_with_history_and_is_byte_identical_per_seed(tmp_path):
    from lerobot.datasets import LeRobotDataset

    env_cfg = MujocoPOMDPEnv(task="HalfCheetah-v5", pomdp="positions_only", episode_length=40)
    first = record_dataset(env_cfg, None, "local/rec", tmp_path / "a", 100, seed=7, action_noise_std=0.1)
    record_dataset(env_cfg, None, "local/rec", tmp_path / "b", 100, seed=7, action_noise_std=0.1)
    record_dataset(env_cfg, None, "local/rec", tmp_path / "c", 100, seed=8)
    assert files(tmp_path / "a") == files(tmp_path / "b")
    assert files(tmp_path / "a") != files(tmp_path / "c")
    assert first.fps == 20 and first.num_episodes == 3 and first.num_frames == 100  # 40 + 40 + 20
    with_history = LeRobotDataset(
        "local/rec", root=tmp_path / "a", delta_timestamps={"observation.state": [-0.05, 0.0]}
    )
    item = with_history[40]  # first frame of the second episode: history padded with itself
    assert item["observation.state"].shape == (2, 8)
    assert item["observation.state_is_pad"].tolist() == [True, False]
    assert np.array_equal(item["observation.state"][0], item["observation.state"][1])
    assert item["action"].shape == (6,) and item["task"] == "HalfCheetah-v5 (positions_only)"
    info = read_recording_info(tmp_path / "a")
    assert info["pomdp"] == "positions_only" and info["dart_action_noise_std"] == 0.1
    assert json.loads((tmp_path / "a/meta/info.json").read_text())["total_episodes"] == 3


def test_dart_noise_changes_executed_actions_not_labels(tmp_path):
    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", pomdp="full", episode_length=30)

    def constant(obs, info, rng):
        return np.full(3, 0.2, dtype=np.float32)

    clean = record_dataset(env_cfg, constant, "local/c", tmp_path / "clean", 30, seed=1, actor_name="const")
    noisy = record_dataset(env_cfg, constant, "local/n", tmp_path / "noisy", 30, seed=1, action_noise_std=0.5)
    assert all(
        np.allclose(clean[i]["action"], 0.2) and np.allclose(noisy[i]["action"], 0.2) for i in range(30)
    )
    assert not np.allclose(clean[29]["observation.state"], noisy[29]["observation.state"])


def test_expert_actor_acts_on_the_true_state(tmp_path):
    seen = []

    def expert(true_state):
        seen.append(true_state.shape)
        return np.zeros(3, dtype=np.float32)

    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", pomdp="positions_only", episode_length=5)
    record_dataset(env_cfg, expert_actor(expert), "local/e", tmp_path / "e", 5, seed=0)
    assert seen == [(11,)] * 5  # the POMDP observation has 5 entries; the expert sees all 11


def test_recording_never_overwrites(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(FileExistsError, match="nothing was overwritten"):
        record_dataset(MujocoPOMDPEnv(task="Hopper-v5"), None, "local/x", tmp_path / "exists", 10)


def test_recordings_use_every_env_option_of_the_config():
    """The recorder builds its env from the config's gym kwargs: frame skip and Ant's contact forces too."""
    from lerobot_primenet.tasks import get_task

    skipped = MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity", frame_skip=1)
    rec = get_task(skipped).recording(skipped)
    assert rec.env.unwrapped.frame_skip == 1 and rec.settings["frame_skip"] == 1
    rec.env.close()
    ant = MujocoPOMDPEnv(task="Ant-v5", pomdp="noisy_velocity", contact_forces=True)
    rec = get_task(ant).recording(ant)
    assert rec.features["observation.state"]["shape"] == (105,) and rec.settings["contact_forces"]
    rec.env.close()
