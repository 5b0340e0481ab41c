"""PrimeNet's priming options: g alone at inference, the authors' released-code form (shared encoder,
relu on zeta), residual priming, and the do(zeta) effect of each."""

from __future__ import annotations

import json

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, lerobot_script, training_batch

from lerobot_primenet.diagnostics import load_checkpoint, run_diagnostics
from lerobot_primenet.policies.primenet.modeling_primenet import pad_to_stack

AUTHORS_CODE = {"share_encoder": True, "stop_gradient": False, "zeta_activation": "relu", "fusion": "late"}


def batch_of(dataset, policy, preprocessor, n: int = 16) -> dict:
    return training_batch(history_dataset(dataset, policy.config.n_obs_steps), range(n), preprocessor)


def adam_steps(policy, batch, steps: int) -> None:
    policy.train()
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    for _ in range(steps):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()


def test_under_stop_gradient_g_trains_exactly_like_key_input_only(state_dataset):
    """With stop-gradient, only g's own loss reaches g: from the same seed and batches, g's weights are
    key-input-only BC's network's weights, step for step."""
    torch.manual_seed(3)
    kio, preprocessor, _ = build_policy(state_dataset, "bc", observation_input="key")
    torch.manual_seed(3)
    primenet, _, _ = build_policy(state_dataset)
    batch = batch_of(state_dataset, primenet, preprocessor)
    adam_steps(kio, batch, 5)
    adam_steps(primenet, batch, 5)
    g, theirs = dict(primenet.model.priming.named_parameters()), dict(kio.network.named_parameters())
    assert g.keys() == theirs.keys()
    assert all(torch.allclose(g[name], theirs[name], atol=1e-6) for name in g)
    # without stop-gradient the main loss moves g away from it
    torch.manual_seed(3)
    unstopped, _, _ = build_policy(state_dataset, stop_gradient=False)
    adam_steps(unstopped, batch, 5)
    moved = dict(unstopped.model.priming.named_parameters())
    assert not all(torch.allclose(moved[name], theirs[name], atol=1e-6) for name in moved)


def test_priming_inference_acts_with_g_alone_and_survives_save_and_load(state_dataset, tmp_path):
    policy, preprocessor, postprocessor = build_policy(state_dataset)
    batch = batch_of(state_dataset, policy, preprocessor, 4)
    history, key = policy.split_batch(batch)
    policy.eval()
    f_action, g_action, _ = policy.model(history, key)
    assert not torch.allclose(f_action, g_action)
    for saved in (policy, preprocessor, postprocessor):
        saved.save_pretrained(tmp_path / "ckpt")
    loaded, loaded_pre, _ = load_checkpoint(tmp_path / "ckpt", {"inference": "priming"})
    assert loaded.config.inference == "priming"
    assert torch.allclose(loaded.predict(history, key), g_action)
    assert torch.allclose(load_checkpoint(tmp_path / "ckpt")[0].predict(history, key), f_action)
    # the mode is saved with the config it was set in
    loaded.save_pretrained(tmp_path / "priming")
    assert json.loads((tmp_path / "priming/config.json").read_text())["inference"] == "priming"
    with pytest.raises(ValueError, match="inference"):
        build_policy(state_dataset, inference="both")


def test_lerobot_eval_runs_a_checkpoint_with_its_priming_module(tmp_path, monkeypatch, hopper_pomdp_dataset):
    monkeypatch.chdir(tmp_path)
    lerobot_script(
        monkeypatch,
        "lerobot-train",
        [
            "--policy.type=primenet",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=test/tiny",
            f"--dataset.root={hopper_pomdp_dataset}",
            "--steps=2",
            "--batch_size=8",
            "--save_freq=2",
            "--env_eval_freq=0",
            "--num_workers=0",
            "--policy.device=cpu",
            "--dataset.use_imagenet_stats=false",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
    )
    checkpoint = tmp_path / "train/checkpoints/last/pretrained_model"
    lerobot_script(
        monkeypatch,
        "lerobot-eval",
        [
            f"--policy.path={checkpoint}",
            "--policy.inference=priming",
            "--policy.device=cpu",
            "--env.type=mujoco_pomdp",
            "--env.task=Hopper-v5",
            "--env.episode_length=10",
            "--env.render_every=0",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    assert json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]["n_episodes"] == 1


def test_residual_priming_starts_as_its_prime_and_learns_a_correction(state_dataset):
    policy, preprocessor, postprocessor = build_policy(state_dataset, residual=True)
    batch = batch_of(state_dataset, policy, preprocessor)
    history, key = policy.split_batch(batch)
    action, prime, _ = policy.model(history, key)
    assert torch.equal(action, prime)  # the correction's last layer is zero
    report = run_diagnostics(policy, preprocessor, postprocessor, state_dataset, samples=40)
    assert report["dozeta_effect"] == pytest.approx(1.0)  # the final action moves with its prime
    adam_steps(policy, batch, 5)
    action, prime, _ = policy.model(history, key)
    assert not torch.allclose(action, prime)
    with pytest.raises(ValueError, match="zeta_source='output'"):
        build_policy(state_dataset, residual=True, zeta_source="late_feature")


def test_shared_encoder_is_the_released_code_network(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset, **AUTHORS_CODE)
    model, cfg = policy.model, policy.config
    assert not hasattr(model, "priming")
    own = sum(p.numel() for p in model.parameters())
    main = sum(p.numel() for p in model.main.parameters())
    assert own - main == cfg.hidden_dims[-1] * cfg.action_dim + cfg.action_dim  # g = one linear head
    batch = batch_of(state_dataset, policy, preprocessor, 8)
    history, key = policy.split_batch(batch)
    _, prime, _ = model(history, key)
    # the key frame goes through the shared encoder repeated to the stack length (a stationary history)
    stationary = {name: frames[:, -1:].expand_as(history[name]) for name, frames in history.items()}
    assert torch.equal(
        pad_to_stack(key, cfg.n_obs_steps)["observation.state"], stationary["observation.state"]
    )
    features, _ = model.main.trunk_features(stationary)
    assert torch.allclose(prime, model.priming_head(features))
    # g's loss trains the shared encoder
    policy.zero_grad()
    policy.bc_loss(prime, policy.target_actions(batch)).mean().backward()
    assert model.main.trunk[0][0].weight.grad.abs().sum() > 0
    for wrong, match in [({"fusion": "middle"}, "fusion"), ({"training_mode": "two_stage"}, "training_mode")]:
        with pytest.raises(ValueError, match=match):
            build_policy(state_dataset, share_encoder=True, **wrong)


def test_relu_on_zeta_hides_its_negative_part_from_f(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset, zeta_activation="relu")
    history, key = policy.split_batch(batch_of(state_dataset, policy, preprocessor, 8))
    zeta = torch.randn(8, policy.config.action_dim)
    assert torch.allclose(
        policy.model.final_action(history, key, zeta),
        policy.model.final_action(history, key, zeta.clamp(min=0)),
    )
    linear, _, _ = build_policy(state_dataset)
    assert not torch.allclose(
        linear.model.final_action(history, key, zeta),
        linear.model.final_action(history, key, zeta.clamp(min=0)),
    )


@pytest.mark.parametrize("options", [{}, AUTHORS_CODE, {"residual": True}, {"fusion": "late"}])
def test_do_zeta_is_defined_for_every_variant(state_dataset, options):
    policy, preprocessor, postprocessor = build_policy(state_dataset, **options)
    report = run_diagnostics(policy, preprocessor, postprocessor, state_dataset, samples=40)
    assert report["dozeta_effect"] >= 0 and "probe_r2_prev_action_from_embedding" in report


def test_a_primenet_sweep_scores_g_alone_and_records_mechanism_curves(tmp_path, monkeypatch):
    """At every evaluation point a PrimeNet-family run also scores its g alone and records the mechanism
    diagnostics; the table gets a `g alone` row and the sweep a mechanism plot."""
    from primenet_test_utils import sweep_runs_in_process

    from lerobot_primenet.bench.sweep import sweep

    sweep_runs_in_process(monkeypatch)
    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "batch_size": 16,
        "eval_episodes": 2,
        "eval_batch_size": 2,
        "eval_points": 3,
        "score_last": 2,
        "mechanism_windows": 20,
        "benchmarks": [
            {
                "name": "hopper_nv",
                "task": "Hopper-v5",
                "pomdp": "noisy_velocity",
                "frames": 60,
                "episode_length": 10,
                "demonstrator": "random",
                "epochs": 3,
            }
        ],
        "methods": [
            {"name": "bc", "policy_type": "bc"},
            {"name": "residual", "policy_type": "primenet", "overrides": {"residual": True}},
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    table = sweep(path, jobs=1)
    run = tmp_path / "bench/runs/hopper_nv/residual/seed0"
    evaluations = json.loads((run / "evaluations.json").read_text())
    assert [e["step"] for e in evaluations] == [4, 8, 12] and all("priming" in e for e in evaluations)
    mechanism = json.loads((run / "mechanism.json").read_text())
    assert [p["step"] for p in mechanism] == [4, 8, 12]
    assert all(
        {"dozeta_effect", "dox_action_change", "probe_r2_prev_action_from_embedding"} <= set(p)
        for p in mechanism
    )
    bc_mechanism = json.loads((tmp_path / "bench/runs/hopper_nv/bc/seed0/mechanism.json").read_text())
    assert len(bc_mechanism) == 3 and "dozeta_effect" not in bc_mechanism[0]  # BC has no prime
    metrics = json.loads((run / "metrics.json").read_text())
    primed = evaluations[1]["priming"]["avg_return"], evaluations[2]["priming"]["avg_return"]
    assert metrics["priming"]["avg_return"] == pytest.approx(sum(primed) / 2)
    rows = table["hopper_nv"]
    assert list(rows) == ["bc", "residual", "residual, g alone"]
    assert set(rows["residual"]["mechanism_curves"]) == {"0"} and "bc, g alone" not in rows
    text = (tmp_path / "bench/table.md").read_text()
    assert text.index("| residual |") < text.index("| residual, g alone |")
    assert (tmp_path / "bench/mechanism.png").exists()


def study_rows(bc, kio, variant, g_alone, dozeta) -> dict:
    from lerobot_primenet.bench.stats import seed_std

    def row(values, **extra):
        mean = sum(values) / len(values)
        return {
            "seeds": len(values),
            "returns": values,
            "return_mean": mean,
            "return_std": seed_std(values),
            **extra,
        }

    curves = {
        str(s): [{"step": 1, "dozeta_effect": 0.0}, {"step": 2, "dozeta_effect": d}]
        for s, d in enumerate(dozeta)
    }
    return {
        "vanilla_bc": row(bc),
        "key_input_only": row(kio),
        "primenet": row(variant, mechanism_curves=curves),
        "primenet, g alone": row(g_alone),
    }


def test_the_study_rule_names_a_form_that_beats_both_baselines_and_flips_when_it_does_not():
    from lerobot_primenet.bench.priming_study import judge

    bc, kio = [1000.0, 1100.0, 1200.0], [1500.0, 1600.0, 1700.0]
    ahead = judge(
        study_rows(bc, kio, [1900.0, 2000.0, 2100.0], [1500.0, 1550.0, 1600.0], [0.9, 1.0, 0.8]), ["primenet"]
    )
    assert ahead["answer"].startswith("yes: primenet") and ahead["variants"][0]["follows_prime"] == "follows"
    assert ahead["variants"][0]["versus_g_alone"]["verdict"] == "ahead"
    # the same form a little lower: ahead of BC, not of key-input-only
    inside = judge(
        study_rows(bc, kio, [1550.0, 1650.0, 1750.0], [1500.0, 1550.0, 1600.0], [0.05, 0.1, 0.1]),
        ["primenet"],
    )
    assert inside["answer"].startswith("no:") and not inside["variants"][0]["beats_both"]
    assert inside["variants"][0]["follows_prime"] == "ignores"
    # no copycat gap: key-input-only is not ahead of BC, so the question is not asked
    one_seed = judge(study_rows(bc[:1], kio[:1], [2000.0], [1500.0], [0.9]), ["primenet"])
    assert one_seed["answer"].startswith("not decided yet")
    no_gap = judge(study_rows(kio, bc, [1900.0, 2000.0, 2100.0], bc, [0.3, 0.3, 0.3]), ["primenet"])
    assert no_gap["answer"].startswith("not asked") and no_gap["variants"][0]["follows_prime"] == "partly"


def test_the_study_page_of_a_column_without_primenet_runs_says_so_instead_of_an_empty_table():
    from lerobot_primenet.bench.priming_study import render

    rows = study_rows([1000.0, 1100.0], [1500.0, 1600.0], [1.0, 2.0], [1.0, 2.0], [0.1, 0.1])
    rows = {k: v for k, v in rows.items() if not k.startswith("primenet")}  # only the baselines finished
    page = render({"a_column": rows}, ["primenet"], "source")
    assert "No PrimeNet-family run has finished yet." in page and "|  |" not in page
    assert "**Answer: no:" in page or "**Answer: not" in page
