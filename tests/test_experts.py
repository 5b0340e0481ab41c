"""Experts: exported actors reproduce stable-baselines3 exactly; shipped experts beat random play."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from lerobot_primenet.experts.expert import Expert, export_sb3_actor, list_shipped


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_exported_actor_matches_sb3_deterministic_policy(tmp_path, algo):
    import stable_baselines3

    env = gym.make("Hopper-v5")
    model = getattr(stable_baselines3, algo)("MlpPolicy", env, seed=0, buffer_size=10)
    exported = export_sb3_actor(model, env, {"env": "Hopper-v5", "algo": algo}, tmp_path / "expert")
    loaded = Expert.load(tmp_path / "expert")
    obs = np.random.default_rng(0).normal(size=(16, 11)).astype(np.float32)
    expected, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(exported(obs), expected, atol=1e-6)
    np.testing.assert_allclose(loaded(obs[0]), expected[0], atol=1e-6)
    assert loaded.card["actor"]["obs_dim"] == 11 and loaded.env_id == "Hopper-v5"


def episode_return(expert: Expert, seed: int) -> float:
    env = gym.make(expert.env_id, **expert.env_kwargs)
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(expert(obs))
        total += float(reward)
        done = terminated or truncated
    return total


@pytest.mark.parametrize("name", sorted(list_shipped()))
def test_shipped_expert_reproduces_its_card(name):
    """One of the card's own evaluation episodes (seeds 20000...) lands within its mean ± 3 std."""
    expert = Expert.shipped(name)
    card = expert.card
    for key in ("algo", "steps", "seed", "wall_time_s", "eval_return_mean", "eval_episodes"):
        assert key in card
    low = card["eval_return_mean"] - 3 * card["eval_return_std"] - 1.0
    high = card["eval_return_mean"] + 3 * card["eval_return_std"] + 1.0
    assert low <= episode_return(expert, seed=20_000) <= high


def test_unknown_shipped_expert_is_a_clear_error():
    with pytest.raises(ValueError, match="No shipped expert named 'Nope-v0'"):
        Expert.shipped("Nope-v0")


def test_expert_training_smoke_resume_and_export(tmp_path):
    """CleanRL-style smoke run of the training script: a few hundred steps, then a resumed run."""
    import csv
    import json

    from lerobot_primenet.experts.train import parse_args, train

    common = [
        "--env",
        "Hopper-v5",
        "--learning_starts",
        "50",
        "--eval_every",
        "100",
        "--eval_episodes",
        "1",
        "--final_eval_episodes",
        "2",
        "--checkpoint_every",
        "100",
        "--run_dir",
        str(tmp_path / "run"),
    ]
    run = tmp_path / "run"
    train(parse_args([*common, "--total_steps", "200"]))
    assert json.loads((run / "state.json").read_text())["steps"] == 200
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "model_200_steps.zip",
        "model_replay_buffer_200_steps.pkl",
    ]  # the latest only
    train(parse_args([*common, "--total_steps", "300"]))  # resumes from the 200-step checkpoint
    rows = list(csv.reader(open(run / "learning_curve.csv")))
    assert [int(r[0]) for r in rows] == [100, 200, 300]
    assert np.load(run / "evaluations.npz")["timesteps"].tolist() == [100, 200, 300]
    card = json.loads((run / "expert.json").read_text())
    assert card["eval_episodes"] == 2 and set(card["selected_from"]) == {"final", "best_snapshot"}
    assert card["steps"] in (100, 200, 300) and (run / "learning_curve.png").exists()
    assert {"python", "torch", "mujoco", "gymnasium", "stable-baselines3"} <= card["environment"][
        "versions"
    ].keys()
    assert card["environment"]["threads"] == 1 and str(tmp_path) not in json.dumps(card)
    Expert.load(run / "expert")(np.zeros(11, dtype=np.float32))

    # a run directory in the layout before SB3's CheckpointCallback resumes too, and moves to the new one
    (run / "checkpoints/model_300_steps.zip").rename(run / "checkpoint.zip")
    (run / "checkpoints/model_replay_buffer_300_steps.pkl").rename(run / "replay_buffer.pkl")
    state = json.loads((run / "state.json").read_text())
    (run / "state.json").write_text(json.dumps({"steps": 300, "wall_time_s": state["wall_time_s"]}))
    train(parse_args([*common, "--total_steps", "400"]))
    assert [int(r[0]) for r in csv.reader(open(run / "learning_curve.csv"))] == [100, 200, 300, 400]
    assert not (run / "checkpoint.zip").exists() and not (run / "replay_buffer.pkl").exists()
    assert json.loads((run / "state.json").read_text())["steps"] == 400
    assert json.loads((run / "state.json").read_text())["wall_time_s"] > state["wall_time_s"]


def test_ppo_with_the_zoo_preset_resumes_with_its_normalisation(tmp_path):
    """On-policy, with ``VecNormalize``: its statistics are checkpointed beside the model and resumed."""
    import csv

    from lerobot_primenet.experts.train import parse_args, train

    common = ["--env=Hopper-v5", "--algo=ppo", "--preset=zoo", "--eval_every=512", "--eval_episodes=1"]
    common += ["--final_eval_episodes=1", "--checkpoint_every=512", f"--run_dir={tmp_path / 'run'}"]
    train(parse_args([*common, "--total_steps=1024"]))
    train(parse_args([*common, "--total_steps=1536"]))
    assert sorted(p.name for p in (tmp_path / "run/checkpoints").iterdir()) == [
        "model_1536_steps.zip",
        "model_vecnormalize_1536_steps.pkl",
    ]
    assert [int(r[0]) for r in csv.reader(open(tmp_path / "run/learning_curve.csv"))] == [512, 1024, 1536]
    Expert.load(tmp_path / "run/expert")(np.zeros(11, dtype=np.float32))


def _buffer(checkpoints, step: int):
    """The replay buffer saved with the checkpoint of ``step``."""
    from stable_baselines3.common.save_util import load_from_pkl

    return load_from_pkl(checkpoints / f"model_replay_buffer_{step}_steps.pkl")


def test_resumed_expert_training_continues_from_its_replay_buffer(tmp_path):
    """An off-policy run resumed at step 150 keeps the transitions it had gathered and appends the next
    100 to them (a fresh buffer would hold only the steps after the resume)."""
    from lerobot_primenet.experts.train import parse_args, train

    run = tmp_path / "run"
    common = ["--env=Hopper-v5", "--learning_starts=50", "--eval_every=150", "--eval_episodes=1"]
    # a buffer larger than the first run's 150 steps (by default it holds total_steps, no more)
    common += [
        "--final_eval_episodes=1",
        "--checkpoint_every=150",
        f"--run_dir={run}",
        '--extra={"buffer_size": 1000}',
    ]
    train(parse_args([*common, "--total_steps=150"]))
    before = _buffer(run / "checkpoints", 150)
    train(parse_args([*common, "--total_steps=250"]))
    after = _buffer(run / "checkpoints", 250)
    # SB3 checkpoints inside a step's callback, before that step's transition is stored
    kept = before.pos
    assert kept >= 149 and after.pos == kept + 100 and not after.full
    np.testing.assert_array_equal(after.observations[:kept], before.observations[:kept])
    np.testing.assert_array_equal(after.actions[:kept], before.actions[:kept])
    assert np.abs(after.observations[kept : after.pos]).sum() > 0


def test_a_resumed_off_policy_run_without_its_replay_buffer_is_a_clear_error(tmp_path):
    from lerobot_primenet.experts.train import parse_args, train

    run = tmp_path / "run"
    common = ["--env=Hopper-v5", "--learning_starts=20", "--eval_every=50", "--eval_episodes=1"]
    common += ["--final_eval_episodes=1", "--checkpoint_every=50", f"--run_dir={run}"]
    train(parse_args([*common, "--total_steps=50"]))
    (run / "checkpoints/model_replay_buffer_50_steps.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="replay buffer"):
        train(parse_args([*common, "--total_steps=100"]))
