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
