"""DAgger: rounds of learner rollouts labelled by a queryable expert, aggregated into the dataset."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch


class CountingExpert:
    """A scripted privileged expert (a fixed linear controller on the true state) that counts queries."""

    def __init__(self):
        self.queries = 0
        self.gain = np.random.default_rng(0).normal(0, 0.1, (3, 11)).astype(np.float32)

    def __call__(self, true_observation):
        self.queries += 1
        assert true_observation.shape == (11,)  # the full state, not the POMDP observation
        return np.clip(self.gain @ true_observation, -1, 1)


def hopper_args(demos, tmp_path, **budget):
    """DAgger on Hopper positions-only demonstrations in ``demos``, into ``tmp_path / "dagger"``."""
    from lerobot_primenet.dagger import DAggerArgs
    from lerobot_primenet.envs import MujocoPOMDPEnv

    return DAggerArgs(
        dataset_root=str(demos),
        repo_id="local/demos",
        output_dir=str(tmp_path / "dagger"),
        env=MujocoPOMDPEnv(task="Hopper-v5", pomdp="positions_only", episode_length=20),
        batch_size=16,
        **budget,
    )


def test_dagger_aggregates_one_frame_per_expert_query(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.dagger import rollout_seed, run_dagger
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv
    from lerobot_primenet.policies.bc.modeling_bc import BCPolicy

    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", pomdp="positions_only", episode_length=20)
    initial = record_dataset(env_cfg, None, "local/demos", tmp_path / "demos", 60, seed=0)
    expert = CountingExpert()
    args = hopper_args(tmp_path / "demos", tmp_path, rounds=3, query_budget=50, steps_per_round=3)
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
    assert [p["steps"] for p in log["passes"]] == [3, 3, 3, 3]  # epochs_per_pass = 0: steps_per_round
    assert [p["frames"] for p in log["passes"]] == [60, 60 + 17, 60 + 34, 60 + 50]
    seeds = [r["episode_seeds"] for r in log["rounds"]]  # rollouts: consecutive seeds of run seed 0's block
    assert seeds[0][0] == rollout_seed(0, 0)
    assert all(later[0] == earlier[1] + 1 for earlier, later in zip(seeds, seeds[1:], strict=False))
    assert seeds[-1][1] - seeds[0][0] + 1 == sum(len(r["learner_returns"]) for r in log["rounds"])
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
        env=UrbanDrivingEnv(traffic="mixed", episode_length=8),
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


def test_dagger_command_line_takes_lerobots_env_flags_and_names_a_bad_one(tmp_path, capsys):
    import draccus
    from draccus.utils import ParsingError

    from lerobot_primenet.dagger import DAggerArgs, main

    flags = [f"--dataset_root={tmp_path}", f"--output_dir={tmp_path / 'out'}"]
    args = draccus.parse(DAggerArgs, args=[*flags, "--env.type=urban_driving", "--env.traffic=mixed"])
    assert (args.env.type, args.env.traffic) == ("urban_driving", "mixed")
    args = draccus.parse(
        DAggerArgs,
        args=[*flags, "--env.type=mujoco_pomdp", "--env.task=Ant-v5", "--env.contact_forces=false"],
    )
    assert (args.env.task, args.env.contact_forces, args.env.pomdp) == ("Ant-v5", False, "noisy_velocity")
    with pytest.raises(SystemExit):
        main([*flags, "--env.type=carla"])
    assert "invalid choice: 'carla'" in capsys.readouterr().err
    with pytest.raises(ParsingError) as refused:  # the env config rejects an unknown traffic level
        main([*flags, "--env.type=urban_driving", "--env.traffic=rush_hour"])
    assert "rush_hour" in repr(refused.value.__cause__ or refused.value)
    with pytest.raises(ValueError, match="--dataset_root"):
        main([f"--output_dir={tmp_path / 'out'}"])
    assert not (tmp_path / "out").exists()


def test_rollout_seeds_never_meet_evaluation_or_recording_seeds():
    """Evaluation resets episode i of run seed s with 100_000 + 1000 * s + i (bench.run.run_one, LeRobot's
    eval_policy), recordings with 0..N; the MuJoCo POMDP noise stream of a reset seed r is seeded r + 1.
    DAgger's rollouts (at most one episode per query of an 8k budget) meet none of them, for any pair of
    run seeds 0..9 with 100 evaluation episodes each, and two run seeds never share a rollout seed."""
    from lerobot_primenet.dagger import ROLLOUT_SEED_STRIDE, rollout_seed

    run_seeds, eval_episodes, query_budget, recorded_episodes = range(10), 100, 8000, 1000
    evaluation = {100_000 + 1000 * s + i for s in run_seeds for i in range(eval_episodes)}
    recording = set(range(recorded_episodes))
    reserved = evaluation | recording
    reserved |= {seed + 1 for seed in reserved}  # their noise streams
    rollouts = {s: [rollout_seed(s, e) for e in range(query_budget)] for s in run_seeds}
    for s, seeds in rollouts.items():
        assert not reserved & set(seeds) and not reserved & {seed + 1 for seed in seeds}, s
    assert len(set().union(*map(set, rollouts.values()))) == len(run_seeds) * query_budget
    with pytest.raises(ValueError, match="outside"):
        rollout_seed(0, ROLLOUT_SEED_STRIDE)


@pytest.fixture(scope="module")
def hopper_demos(tmp_path_factory):
    """60 frames (3 episodes of 20 steps) of Hopper with positions only."""
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    root = tmp_path_factory.mktemp("demos") / "demos"
    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", pomdp="positions_only", episode_length=20)
    record_dataset(env_cfg, None, "local/demos", root, 60, seed=0)
    return root


def test_epochs_per_pass_trains_epochs_times_batches_of_each_aggregate(tmp_path, hopper_demos):
    from lerobot_primenet.dagger import run_dagger

    # steps_per_round is ignored when epochs_per_pass > 0
    args = hopper_args(
        hopper_demos, tmp_path, rounds=2, query_budget=10, steps_per_round=1000, epochs_per_pass=2
    )
    log = run_dagger(args, expert=CountingExpert())
    frames = [60, 65, 70]  # the aggregate each of the rounds + 1 passes trains on
    assert [p["frames"] for p in log["passes"]] == frames
    assert [p["steps"] for p in log["passes"]] == [2 * math.ceil(n / 16) for n in frames] == [8, 10, 10]
    assert [p["epochs"] for p in log["passes"]] == [2, 2, 2]
    assert log["total_steps"] == 28 and log["total_epochs"] == 6
    saved = json.loads((tmp_path / "dagger/dagger_log.json").read_text())
    assert saved["passes"] == log["passes"]


class LinearToZero:
    """A scheduler preset (``build(optimizer, num_training_steps)``) that records its build and steps."""

    def __init__(self):
        self.built_for, self.steps = None, 0

    def build(self, optimizer, num_training_steps):
        self.built_for = num_training_steps
        scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: 1 - s / num_training_steps)
        step = scheduler.step

        def counted_step():
            self.steps += 1
            step()

        scheduler.step = counted_step
        return scheduler


@pytest.mark.parametrize("clip", [0.5, 0.0, None])
def test_a_training_pass_uses_the_presets_clipping_and_scheduler(monkeypatch, hopper_demos, clip):
    """DAgger's passes train as fast_train does: the optimizer preset, its grad_clip_norm (0 or None: no
    clipping) and the scheduler preset built over the pass's steps and stepped once per step."""
    from lerobot.optim import AdamConfig
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    from lerobot_primenet.training import open_training_dataset, train_policy

    config = make_policy_config("bc", device="cpu", push_to_hub=False)
    dataset = open_training_dataset("local/demos", hopper_demos, config)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    preset = AdamConfig(lr=1e-3)
    preset.grad_clip_norm = clip
    scheduler = LinearToZero()
    monkeypatch.setattr(policy.config, "get_optimizer_preset", lambda: preset)
    monkeypatch.setattr(policy.config, "get_scheduler_preset", lambda: scheduler)
    clipped = []
    real_clip = torch.nn.utils.clip_grad_norm_

    def spy(parameters, max_norm, *rest, **kwargs):
        clipped.append(max_norm)
        return real_clip(parameters, max_norm, *rest, **kwargs)

    monkeypatch.setattr(torch.nn.utils, "clip_grad_norm_", spy)
    before = [p.detach().clone() for p in policy.parameters()]
    result = train_policy(policy, preprocessor, dataset, steps=5, batch_size=16, seed=0)
    assert clipped == ([clip] * 5 if clip else [])
    assert scheduler.built_for == 5 and scheduler.steps == 5
    assert result["final_lr"] == pytest.approx(0.0) and result["scheduler"] == "LinearToZero"
    assert result["steps"] == 5 and result["frames"] == 60 and result["grad_clip_norm"] == (clip or None)
    assert any(not torch.equal(a, b) for a, b in zip(before, policy.parameters(), strict=True))  # it trained


def test_a_training_pass_without_a_scheduler_keeps_the_learning_rate(monkeypatch, hopper_demos):
    from lerobot.optim import AdamConfig
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    from lerobot_primenet.training import open_training_dataset, train_policy

    config = make_policy_config("bc", device="cpu", push_to_hub=False)
    dataset = open_training_dataset("local/demos", hopper_demos, config)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    monkeypatch.setattr(policy.config, "get_optimizer_preset", lambda: AdamConfig(lr=1e-3))
    monkeypatch.setattr(policy.config, "get_scheduler_preset", lambda: None)
    result = train_policy(policy, preprocessor, dataset, steps=3, batch_size=16, seed=0)
    assert result["scheduler"] is None and result["final_lr"] == 1e-3


def test_a_budget_larger_than_the_seed_block_runs_and_only_leaving_the_block_is_refused(
    tmp_path, hopper_demos, monkeypatch
):
    """The query budget may exceed the run's block of rollout seeds (episodes are many queries long); a run
    whose rollouts would start an episode past its block stops and says so. Here a block of 3 seeds: 50
    queries in episodes of 20 steps take 3 episodes and fit, 70 take 4 and do not."""
    import lerobot_primenet.dagger as dagger

    monkeypatch.setattr(dagger, "ROLLOUT_SEED_STRIDE", 3)
    log = dagger.run_dagger(
        hopper_args(hopper_demos, tmp_path / "fits", rounds=1, query_budget=50, steps_per_round=1),
        expert=CountingExpert(),
    )
    assert log["total_queries"] == 50
    assert log["rounds"][0]["episode_seeds"] == [dagger.rollout_seed(0, 0), dagger.rollout_seed(0, 2)]
    with pytest.raises(ValueError, match="Rollout episode 3 is outside 0..2"):
        dagger.run_dagger(
            hopper_args(hopper_demos, tmp_path / "leaves", rounds=1, query_budget=70, steps_per_round=1),
            expert=CountingExpert(),
        )
