"""The paper's MuJoCo protocol as configuration: linear LR decay, epoch sampling, the appendix's output
fusion, Ant without contact forces, PPO experts and the last-three-evaluations score."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, training_batch

from lerobot_primenet.bench.run import run_score
from lerobot_primenet.common.schedulers import LinearDecaySchedulerConfig
from lerobot_primenet.fast_data import EpochSampler


def _scheduler(steps: int, warmup: int = 0):
    optimizer = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=1e-3)
    return optimizer, LinearDecaySchedulerConfig(num_warmup_steps=warmup).build(optimizer, steps)


def test_linear_decay_falls_linearly_to_zero():
    optimizer, scheduler = _scheduler(steps=10)
    rates = []
    for _ in range(10):
        rates.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    np.testing.assert_allclose(rates, [1e-3 * (1 - s / 10) for s in range(10)])
    assert optimizer.param_groups[0]["lr"] == 0.0


def test_linear_decay_resumes_from_its_state():
    optimizer, scheduler = _scheduler(steps=8, warmup=2)
    for _ in range(5):
        optimizer.step()
        scheduler.step()
    state = scheduler.state_dict()
    resumed_optimizer, resumed = _scheduler(steps=8, warmup=2)
    resumed.load_state_dict(state)
    resumed_optimizer.param_groups[0]["lr"] = resumed.get_last_lr()[0]
    for _ in range(3):
        assert resumed_optimizer.param_groups[0]["lr"] == pytest.approx(optimizer.param_groups[0]["lr"])
        for opt, sch in ((optimizer, scheduler), (resumed_optimizer, resumed)):
            opt.step()
            sch.step()


def test_plugin_policies_default_to_linear_decay_and_can_turn_it_off():
    from lerobot_primenet import PrimeNetConfig

    assert isinstance(PrimeNetConfig().get_scheduler_preset(), LinearDecaySchedulerConfig)
    assert PrimeNetConfig(lr_schedule="constant").get_scheduler_preset() is None
    assert PrimeNetConfig(optimizer_grad_clip_norm=0.0).get_optimizer_preset().grad_clip_norm == 0.0
    with pytest.raises(ValueError, match="lr_schedule"):
        PrimeNetConfig(lr_schedule="cosine")


@pytest.mark.parametrize("frames,batch", [(10, 3), (12, 4), (5, 8)])
def test_epoch_sampler_visits_every_frame_once_per_epoch(frames, batch):
    sampler = EpochSampler(frames, batch, torch.Generator().manual_seed(0))
    for _ in range(3):
        epoch = [sampler.next_indices() for _ in range(sampler.batches_per_epoch())]
        assert sorted(torch.cat(epoch).tolist()) == list(range(frames))
        assert [len(b) for b in epoch[:-1]] == [batch] * (len(epoch) - 1)


def test_epoch_sampler_resumes_mid_epoch():
    sampler = EpochSampler(11, 4, torch.Generator().manual_seed(3))
    for _ in range(4):
        sampler.next_indices()
    state = sampler.state_dict()
    expected = [sampler.next_indices().tolist() for _ in range(6)]
    resumed = EpochSampler(11, 4, torch.Generator().manual_seed(99))
    resumed.load_state_dict(state)
    assert [resumed.next_indices().tolist() for _ in range(6)] == expected


def test_score_is_the_mean_of_the_last_three_evaluations():
    evaluations = [{"step": s, "avg_return": r} for s, r in [(30, 3.0), (10, 100.0), (40, 5.0), (20, 1.0)]]
    assert run_score(evaluations, 3) == pytest.approx((1.0 + 3.0 + 5.0) / 3)
    assert run_score(evaluations, 1) == 5.0
    with pytest.raises(ValueError, match="fewer than score_last"):
        run_score(evaluations[:2], 3)


def test_output_fusion_is_the_appendix_network(state_dataset):
    torch.manual_seed(0)
    policy, preprocessor, _ = build_policy(state_dataset)
    assert policy.config.fusion == "auto" and policy.config.fusion_stage == "output"
    main, action_dim = policy.model.main, policy.config.action_dim
    assert main.head.out_features == action_dim  # f is a complete MLP with an action-sized output
    assert (main.output_fusion.in_features, main.output_fusion.out_features) == (2 * action_dim, action_dim)
    data = history_dataset(state_dataset, policy.config.n_obs_steps)
    batch = training_batch(data, range(8), preprocessor)
    history, key = policy.split_batch(batch)
    action, priming_action, zeta = policy.model(history, key)
    assert action.shape == priming_action.shape == (8, action_dim)
    out_with, _ = main(history, zeta)
    out_without, _ = main(history, torch.zeros_like(zeta))
    assert not torch.allclose(out_with, out_without)  # the final layer sees [f_out, zeta]
    # stop-gradient: the main loss reaches no priming parameter
    policy.zero_grad()
    policy.bc_loss(action, policy.target_actions(batch)).mean().backward()
    assert all(p.grad is None or torch.all(p.grad == 0) for p in policy.model.priming.parameters())
    assert main.output_fusion.weight.grad is not None and torch.any(main.output_fusion.weight.grad != 0)


def test_camera_inputs_keep_the_carla_fusion(image_dataset):
    policy, _, _ = build_policy(image_dataset, image_feature_dim=16)
    assert policy.config.fusion_stage == "late"


def test_ant_without_contact_forces_has_27_noised_dims():
    from lerobot_primenet.envs.mujoco_pomdp import make_mujoco_pomdp_env

    env = make_mujoco_pomdp_env("Ant-v5", pomdp="noisy_velocity", render_mode=None)
    obs, info = env.reset(seed=0)
    assert obs["agent_pos"].shape == (27,) and info["true_observation"].shape == (27,)
    assert env.velocity_idx.tolist() == list(range(13, 27))  # 13 positions, then the 14 velocities
    diff = obs["agent_pos"] - info["true_observation"]
    assert np.all(diff[:13] == 0) and np.all(diff[13:] != 0) and 0.05 < diff[13:].std() < 0.5
    with_forces = make_mujoco_pomdp_env(
        "Ant-v5", pomdp="positions_only", render_mode=None, contact_forces=True
    )
    assert with_forces.observation_space["agent_pos"].shape == (105 - 14,)
    with pytest.raises(ValueError, match="no contact forces"):
        make_mujoco_pomdp_env("Hopper-v5", render_mode=None, contact_forces=True)


def test_frame_skip_rescales_the_time_limit_and_the_reward():
    from lerobot_primenet.envs.mujoco_pomdp import make_mujoco_pomdp_env

    default = make_mujoco_pomdp_env("Hopper-v5", pomdp="full", render_mode=None)
    fast = make_mujoco_pomdp_env("Hopper-v5", pomdp="full", render_mode=None, frame_skip=1)
    assert (default.time_limit, fast.time_limit) == (1000, 4000)
    assert fast.reward_scale == pytest.approx(0.25) and default.reward_scale == 1.0
    assert fast.unwrapped.dt == pytest.approx(default.unwrapped.dt / 4)


def test_ppo_actor_export_matches_sb3_with_normalisation(tmp_path):
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from lerobot_primenet.experts.expert import Expert, export_sb3_actor

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Hopper-v5")]))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, seed=0, policy_kwargs={"net_arch": [16, 16]})
    model.learn(128)  # updates the normalisation statistics
    exported = export_sb3_actor(model, gym.make("Hopper-v5"), {"env": "Hopper-v5"}, tmp_path / "ppo", venv)
    loaded = Expert.load(tmp_path / "ppo")
    obs = np.random.default_rng(0).normal(size=(6, 11)).astype(np.float32) * 3
    venv.training = False
    expected = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_allclose(loaded(obs), expected, atol=1e-5)
    np.testing.assert_allclose(exported(obs), expected, atol=1e-5)
    assert loaded.card["actor"]["output"] == "clip" and loaded.card["actor"]["activation"] == "tanh"


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_sbx_actor_export_matches_its_deterministic_policy(tmp_path, algo):
    import gymnasium as gym
    import sbx

    from lerobot_primenet.experts.expert import Expert, export_sb3_actor

    env = gym.make("Hopper-v5")
    model = getattr(sbx, algo)("MlpPolicy", env, seed=0, buffer_size=10, policy_kwargs={"net_arch": [16, 8]})
    export_sb3_actor(model, env, {"env": "Hopper-v5"}, tmp_path / "sbx")
    loaded = Expert.load(tmp_path / "sbx")
    obs = np.random.default_rng(0).normal(size=(6, 11)).astype(np.float32)
    np.testing.assert_allclose(loaded(obs), model.predict(obs, deterministic=True)[0], atol=1e-5)
    assert loaded.card["actor"]["net_arch"] == [16, 8] and loaded.card["actor"]["output"] == "tanh"


def test_a_non_finite_observation_is_refused_by_name(state_dataset):
    from lerobot_primenet.common.modeling_history import NonFiniteActionError
    from lerobot_primenet.common.processor_history import NonFiniteInputError

    policy, preprocessor, _ = build_policy(state_dataset)
    policy.eval()
    frame = {"observation.state": torch.zeros(2, 11)}
    frame["observation.state"][1, 4] = float("nan")
    with pytest.raises(NonFiniteInputError, match="`observation.state` holds 1 non-finite"):
        preprocessor(frame)
    with pytest.raises(NonFiniteInputError, match="observation.state"):
        policy.select_action(frame)
    with torch.no_grad():
        policy.model.main.head.bias.fill_(float("inf"))
    policy.reset()
    with pytest.raises(NonFiniteActionError, match="non-finite action"):
        policy.select_action({"observation.state": torch.zeros(2, 11)})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_the_finite_check_finds_one_bad_value_and_passes_large_finite_ones(bad):
    from lerobot_primenet.common.processor_history import NonFiniteInputError, check_finite

    images = torch.rand(4, 7, 1, 8, 16)
    check_finite({"observation.image": images}, ["observation.image"])
    huge = torch.full((3, 5), 3e38)  # finite, but its sum overflows float32
    check_finite({"observation.state": huge}, ["observation.state"])
    images[2, 6, 0, 7, 15] = bad
    with pytest.raises(
        NonFiniteInputError, match=r"`observation.image` holds 1 non-finite .* \[2, 6, 0, 7, 15\]"
    ):
        check_finite({"observation.image": images}, ["observation.image"])
    huge[1, 1] = bad
    with pytest.raises(NonFiniteInputError, match="`observation.state` holds 1 non-finite"):
        check_finite({"observation.state": huge}, ["observation.state"])


def test_recording_and_the_fast_path_refuse_non_finite_frames(tmp_path):
    from conftest import make_dataset
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.datasets.recording import NonFiniteFrameError, checked_frame
    from lerobot_primenet.fast_data import InMemoryWindows

    with pytest.raises(NonFiniteFrameError, match="Episode 3, frame 7: `observation.state`"):
        checked_frame({"observation.state": np.array([0.0, np.inf]), "task": "t"}, 3, 7)
    dataset = make_dataset(tmp_path / "ok", n_episodes=2, episode_length=5)
    InMemoryWindows(LeRobotDataset(dataset.repo_id, root=dataset.root), None)
    table = dataset.root / "data"
    import pyarrow.parquet as pq

    path = next(table.rglob("*.parquet"))
    data = pq.read_table(path).to_pandas()
    data.at[7, "observation.state"] = np.full(11, np.nan, dtype=np.float32)
    data.to_parquet(path)
    with pytest.raises(ValueError, match="episode 1, frame 2"):
        InMemoryWindows(LeRobotDataset(dataset.repo_id, root=dataset.root), None)


def _plateau(patience=3, smoothing=1, lr=2e-4):
    from lerobot_primenet.common.schedulers import PlateauDecaySchedulerConfig

    optimizer = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=lr)
    config = PlateauDecaySchedulerConfig(patience=patience, smoothing_steps=smoothing)
    return optimizer, config.build(optimizer, 1000)


def test_plateau_decay_triggers_on_a_flat_loss_and_not_on_a_falling_one():
    optimizer, falling = _plateau()
    for step in range(20):
        falling.observe(1.0 / (step + 1))
    assert falling.scale == 1.0 and falling.decays == 0
    optimizer, flat = _plateau()
    for _ in range(7):
        flat.observe(1.0)  # the first sets the best; 3 flat steps decay, 3 more decay again
    assert flat.decays == 2 and flat.scale == pytest.approx(0.01)


def test_plateau_decay_ends_below_its_minimum_rate_and_resumes():
    optimizer, scheduler = _plateau(patience=1)
    for _ in range(4):
        scheduler.observe(1.0)
    assert scheduler.decays == 3 and scheduler.scale == pytest.approx(1e-3)  # 2e-7, still >= 1e-7
    state = scheduler.state_dict()
    _, resumed = _plateau(patience=1)
    resumed.load_state_dict(state)
    resumed.observe(1.0)
    assert resumed.finished and resumed.get_lr() == [0.0]


def test_plateau_decay_resumes_through_lerobots_checkpoint_files(tmp_path):
    from lerobot.optim.schedulers import load_scheduler_state, save_scheduler_state

    _, scheduler = _plateau(patience=2)
    for loss in (1.0, 0.5, 0.5):
        scheduler.observe(loss)
    save_scheduler_state(scheduler, tmp_path)
    resumed = load_scheduler_state(_plateau(patience=2)[1], tmp_path)
    assert (resumed.smoothed, resumed.best, resumed.bad_steps) == (0.5, 0.5, 1)
    resumed.observe(0.5)
    assert resumed.decays == 1


def test_a_plugin_policy_reports_its_loss_to_the_plateau_schedule(state_dataset):
    from lerobot_primenet.common.schedulers import PlateauDecaySchedulerConfig

    torch.manual_seed(0)
    policy, preprocessor, _ = build_policy(state_dataset, lr_schedule="plateau_decay")
    assert isinstance(policy.config.get_scheduler_preset(), PlateauDecaySchedulerConfig)
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    scheduler = policy.config.get_scheduler_preset().build(optimizer, 100)
    batch = training_batch(history_dataset(state_dataset, policy.config.n_obs_steps), range(8), preprocessor)
    policy.train()
    loss, _ = policy.forward(batch)
    loss.backward()
    optimizer.step()
    scheduler.step()
    assert scheduler.smoothed == pytest.approx(loss.item())


def test_a_protocol_column_table_2_lacks_is_summarised_without_a_paper_ratio():
    from lerobot_primenet.bench import paper

    row = lambda returns: {"returns": returns, "return_mean": float(np.mean(returns)), "seeds": len(returns)}  # noqa: E731
    sweep = {
        "config": {
            "benchmarks": [
                {"name": "walker2d_noisy_velocity", "epochs": 1000},
                {"name": "short", "epochs": 10},
            ]
        },
        "results": {
            "walker2d_noisy_velocity": {"vanilla_bc": row([1.0, 2.0, 3.0]), "primenet": row([2.0, 3.0, 4.0])},
            "short": {"vanilla_bc": row([1.0]), "primenet": row([1.0])},
        },
    }
    assert paper.paper_columns(sweep) == []  # not one of table 2's columns
    assert paper.protocol_columns(sweep) == [
        "walker2d_noisy_velocity"
    ]  # the short budget is not the protocol
    text = "\n".join(paper.summary_table(sweep["results"], ["walker2d_noisy_velocity"]))
    assert "| walker2d_noisy_velocity | 1.50 | – (no column) | +1 [" in text and "(3 vs 3 seeds)" in text
