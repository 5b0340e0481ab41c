"""Budget rules other than equal gradient steps: "equal_compute" (a reference method's recorded training
seconds) and "converged" (early stopping on held-out demonstrations), in a sweep."""

from __future__ import annotations

import json

import pytest
from primenet_test_utils import sweep_runs_in_process

from lerobot_primenet.bench.budget import reference_train_s, seconds_per_step, steps_for_seconds
from lerobot_primenet.bench.config import Method


def _fake_run(folder, bench, method, seed, train_s):
    run = folder / "runs" / bench / method / f"seed{seed}"
    run.mkdir(parents=True)
    metrics = {"seed": seed, "train_s": train_s, "avg_return": 1.0, "pc_success": 0.0}
    (run / "metrics.json").write_text(json.dumps(metrics))


def test_the_equal_compute_budget_is_the_reference_runs_mean_training_time(tmp_path):
    ours, theirs = tmp_path / "stock", tmp_path / "plugin"
    _fake_run(theirs, "hopper", "primenet", 0, 1000.0)
    _fake_run(theirs, "hopper", "primenet", 1, 1400.0)
    _fake_run(theirs, "hopper", "bc", 0, 50.0)  # another method's runs do not count
    (theirs / "runs/hopper/primenet/seed2").mkdir()  # an unfinished run (no metrics) does not count
    budget_s, seconds, folder = reference_train_s([ours, theirs], "hopper", "primenet")
    assert budget_s == 1200.0 and seconds == [1000.0, 1400.0] and folder == theirs
    _fake_run(ours, "hopper", "primenet", 0, 600.0)  # this sweep's own reference runs come first
    assert reference_train_s([ours, theirs], "hopper", "primenet")[0] == 600.0
    with pytest.raises(FileNotFoundError, match="No finished run of primenet on ant"):
        reference_train_s([ours, theirs], "ant", "primenet")
    # 1200 s at 0.05 s per step: 24000 steps, kept a multiple of the 10 evaluation points
    assert steps_for_seconds(1200.0, 0.05, multiple=10) == 24000
    assert steps_for_seconds(1200.0, 0.07, multiple=10) == 17140
    assert steps_for_seconds(1.0, 0.5, multiple=10) == 10


def test_the_step_rate_leaves_the_first_logged_step_out():
    rows = [{"step": 2, "time_s": 5.0}, {"step": 4, "time_s": 5.2}, {"step": 202, "time_s": 25.0}]
    assert seconds_per_step(rows) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="at least two"):
        seconds_per_step(rows[:1])


def test_a_budget_other_than_steps_is_refused_where_it_cannot_apply():
    with pytest.raises(ValueError, match="unknown budget 'epochs'"):
        Method(name="m", policy_type="bc", budget="epochs")
    with pytest.raises(ValueError, match="needs the fast_train trainer"):
        Method(name="m", policy_type="bc", budget="converged", trainer="dagger")
    with pytest.raises(ValueError, match="early_stopping is set but the budget is 'steps'"):
        Method(name="m", policy_type="bc", early_stopping={"patience": 2})
    with pytest.raises(ValueError, match="calibration_overrides are set but the budget is 'converged'"):
        Method(name="m", policy_type="bc", budget="converged", calibration_overrides={"x": 1})


def test_the_timing_run_gets_the_calibration_overrides_and_the_run_does_not(tmp_path, monkeypatch):
    from lerobot_primenet.bench import run
    from lerobot_primenet.bench.config import SweepConfig

    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 30,
        "batch_size": 16,
        "eval_episodes": 1,
        "benchmarks": [{"name": "hopper_nv", "demonstrator": "random"}],
        "methods": [
            {
                "name": "timed",
                "policy_type": "vqbet",
                "budget": "equal_compute",
                "overrides": {"n_vqvae_training_steps": 500},
                "calibration_overrides": {"n_vqvae_training_steps": 1},
            }
        ],
    }
    (tmp_path / "sweep.json").write_text(json.dumps(config))
    cfg = SweepConfig.load(tmp_path / "sweep.json")
    _fake_run(tmp_path / "bench", "hopper_nv", "primenet", 0, 10.0)
    seen = []
    monkeypatch.setattr(run, "time_steps", lambda *args: seen.append(args[5]) or 0.5)
    method, overrides = cfg.methods[0], {"n_vqvae_training_steps": 500}
    out = tmp_path / "bench/runs/hopper_nv/timed/seed0"
    steps, budget = run.planned_steps(cfg, cfg.benchmarks[0], method, 0, out, tmp_path, overrides)
    assert seen == [{"n_vqvae_training_steps": 1}] and overrides == {"n_vqvae_training_steps": 500}
    assert steps == 20 and budget["s_per_step"] == 0.5


@pytest.mark.slow
def test_a_sweep_trains_to_a_reference_time_and_to_convergence(tmp_path, monkeypatch):
    from lerobot_primenet.bench.config import SweepConfig
    from lerobot_primenet.bench.sweep import missing_runs, sweep

    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 30,
        "batch_size": 16,
        "eval_episodes": 2,
        "eval_batch_size": 2,
        # periodic evaluation, scored on the last two: the timing run is built without it
        "eval_points": 2,
        "score_last": 2,
        "benchmarks": [
            {
                "name": "hopper_nv",
                "task": "Hopper-v5",
                "pomdp": "noisy_velocity",
                "frames": 80,
                "episode_length": 10,
                "demonstrator": "random",
            }
        ],
        "methods": [
            {"name": "timed", "policy_type": "bc", "budget": "equal_compute", "compute_reference": "bc"},
            {"name": "bc", "policy_type": "bc"},
            {
                "name": "converged",
                "policy_type": "bc",
                "budget": "converged",
                # no validation improves by 90%: stops at the 2nd validation after the first (step 6)
                "early_stopping": {"every": 2, "patience": 2, "min_delta": 0.9, "validation_frames": 30},
            },
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    assert [run[1] for run in missing_runs(SweepConfig.load(path))] == ["bc", "converged", "timed"]
    # the reference's time as its run recorded it (its start-up would dominate a real one this small)
    _fake_run(tmp_path / "bench", "hopper_nv", "bc", 0, 4.0)
    sweep_runs_in_process(monkeypatch)
    sweep(path, jobs=2)
    runs = tmp_path / "bench/runs/hopper_nv"
    reference = json.loads((runs / "bc/seed0/metrics.json").read_text())
    timed = json.loads((runs / "timed/seed0/metrics.json").read_text())
    budget = timed["budget"]
    assert budget["reference_train_s"] == [reference["train_s"]] and budget["reference"] == "bc"
    expected = steps_for_seconds(reference["train_s"], budget["s_per_step"], multiple=2)
    assert json.loads((runs / "timed/seed0/config.json").read_text())["steps"] == expected
    assert json.loads((runs / "timed/seed0/trained.json").read_text())["steps"] == expected
    assert not (runs / "timed/seed0.timing").exists()
    converged = json.loads((runs / "converged/seed0/metrics.json").read_text())
    assert [row["step"] for row in converged["validation_curve"]] == [2, 4, 6]
    assert converged["best_step"] == 2 and converged["step"] == 6
    assert json.loads((runs / "converged/seed0/trained.json").read_text())["steps"] == 6
    # the report keeps the curve and plots it, with the step whose checkpoint was kept
    results = json.loads((tmp_path / "bench/results.json").read_text())["results"]["hopper_nv"]
    assert results["converged"]["validation_curves"]["0"] == {
        "best_step": 2,
        "curve": converged["validation_curve"],
    }
    assert "validation_curves" not in results["bc"] and (tmp_path / "bench/validation_loss.png").exists()
    validation = tmp_path / "bench/datasets/hopper_nv__validation"
    assert json.loads((validation / "meta/info.json").read_text())["total_frames"] == 30
