"""DAgger: rounds of learner rollouts labelled by a queryable expert, aggregated into the dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest


class CountingExpert:
    """A scripted privileged expert (a fixed linear controller on the true state) that counts queries."""

    def __init__(self):
        self.queries = 0
        self.gain = np.random.default_rng(0).normal(0, 0.1, (3, 11)).astype(np.float32)

    def __call__(self, true_observation):
        self.queries += 1
        assert true_observation.shape == (11,)  # the full state, not the POMDP observation
        return np.clip(self.gain @ true_observation, -1, 1)


def test_dagger_aggregates_one_frame_per_expert_query(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.dagger import DAggerArgs, run_dagger
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv
    from lerobot_primenet.modeling_baselines import BCPolicy

    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", pomdp="positions_only", episode_length=20)
    initial = record_dataset(env_cfg, None, "local/demos", tmp_path / "demos", 60, seed=0)
    expert = CountingExpert()
    args = DAggerArgs(
        dataset_root=str(tmp_path / "demos"),
        repo_id="local/demos",
        output_dir=str(tmp_path / "dagger"),
        task="Hopper-v5",
        pomdp="positions_only",
        episode_length=20,
        rounds=3,
        query_budget=50,
        steps_per_round=3,
        batch_size=16,
    )
    log = run_dagger(args, expert=expert)
    assert expert.queries == log["total_queries"] == 50
    assert [r["queries"] for r in log["rounds"]] == [17, 17, 16]
    aggregated = LeRobotDataset("local/demos", root=tmp_path / "dagger/dataset")
    assert aggregated.num_frames == initial.num_frames + 50
    assert [r["dataset_frames"] for r in log["rounds"]] == [60 + 17, 60 + 34, 60 + 50]
    assert LeRobotDataset("local/demos", root=tmp_path / "demos").num_frames == 60  # input untouched
    policy = BCPolicy.from_pretrained(tmp_path / "dagger/pretrained_model")
    assert policy.config.input_features["observation.state"].shape == (5,)
    assert (
        json.loads((tmp_path / "dagger/dataset/meta/primenet_recording.json").read_text())["dagger_queries"]
        == 50
    )
    with pytest.raises(FileExistsError):
        run_dagger(args, expert=expert)


def test_dagger_on_driving_writes_recorder_frames_labelled_by_the_rule_expert(tmp_path):
    """Driving DAgger: the learner sees the image history, the rule-based driver labels the true state,
    and every aggregated frame has the recorder's layout (grayscale frame + privileged state)."""
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.dagger import DAggerArgs, run_dagger
    from lerobot_primenet.datasets import expert_actor, record_dataset
    from lerobot_primenet.diagnostics import load_checkpoint
    from lerobot_primenet.envs import UrbanDrivingEnv
    from lerobot_primenet.envs.configuration_urban_driving import IMAGE_KEY
    from lerobot_primenet.experts.driving import DrivingExpert

    rule = DrivingExpert()
    record_dataset(
        UrbanDrivingEnv(traffic="mixed", episode_length=8),
        expert_actor(rule),
        "local/drive",
        tmp_path / "demos",
        16,
        seed=0,
    )
    args = DAggerArgs(
        dataset_root=str(tmp_path / "demos"),
        repo_id="local/drive",
        output_dir=str(tmp_path / "dagger"),
        env="urban_driving",
        episode_length=8,
        policy_overrides={"n_obs_steps": 3},
        rounds=2,
        query_budget=10,
        steps_per_round=2,
        batch_size=8,
    )
    log = run_dagger(args)  # the default expert: the rule-based driver
    assert log["total_queries"] == 10 and log["final_frames"] == 26
    aggregated = LeRobotDataset("local/drive", root=tmp_path / "dagger/dataset")
    assert aggregated.meta.features[IMAGE_KEY]["shape"] == (64, 128, 1)
    assert aggregated.meta.stats[IMAGE_KEY]["mean"].shape == (1, 1, 1)  # grayscale stats stay 1-channel
    for index in (16, 25):  # frames DAgger added: label = the rule expert on the stored true state
        frame = aggregated[index]
        assert frame[IMAGE_KEY].shape == (1, 64, 128)
        expected = rule(frame["expert.state"].numpy())
        np.testing.assert_allclose(frame["action"].numpy(), expected, atol=1e-6)
    policy, _, _ = load_checkpoint(tmp_path / "dagger/pretrained_model")
    assert IMAGE_KEY in policy.config.input_features and policy.config.n_obs_steps == 3


def test_dagger_rejects_an_unknown_env_or_traffic_level():
    from lerobot_primenet.dagger import DAggerArgs, env_config

    with pytest.raises(ValueError, match="carla"):
        env_config(DAggerArgs(env="carla"))
    with pytest.raises(ValueError, match="rush_hour"):
        env_config(DAggerArgs(env="urban_driving", traffic="rush_hour"))
