"""The PrimeNet verdict (lerobot_primenet.bench.verdict): "ahead / inside / below" by the 95% bootstrap
interval of the gap on hand-made sweep results, and the committed verdict.md files equal to what their
results.json give."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lerobot_primenet.bench import verdict as primenet_verdict
from lerobot_primenet.bench.stats import difference_ci, seed_std, verdict


def _mujoco(*returns: float) -> dict:
    values = list(returns)
    return {
        "seeds": len(values),
        "returns": values,
        "return_mean": float(np.mean(values)),
        "return_std": seed_std(values),
    }


def _driving(**levels: list[float]) -> dict:
    seeds = len(next(iter(levels.values())))
    return {
        "seeds": seeds,
        **{
            f"{lv}/pc_success": {"mean": float(np.mean(v)), "std": seed_std(v), "values": list(v)}
            for lv, v in levels.items()
        },
    }


def _sweep(results: dict) -> dict:
    return {
        "command": "python -m lerobot_primenet.bench.sweep x.json",
        "commit": "abc1234",
        "date": "2026-12-17",
        "config": {"methods": []},
        "results": results,
    }


def test_seed_std_is_the_sample_std():
    assert seed_std([1.0, 2.0, 3.0]) == pytest.approx(1.0)  # ddof=1; ddof=0 would give 0.816
    assert seed_std([5.0]) is None


def test_the_interval_flips_the_verdict_on_a_constructed_example():
    primenet = [10.0, 11.0, 12.0]
    assert verdict(difference_ci(primenet, [0.0, 1.0, 2.0])) == "ahead"
    assert verdict(difference_ci(primenet, [20.0, 21.0, 22.0])) == "below"
    # the same gap of 1 is inside with overlapping spreads ...
    assert verdict(difference_ci(primenet, [6.0, 10.0, 14.0])) == "inside"
    # ... and ahead when both rows are tight
    assert verdict(difference_ci([11.0, 11.1, 11.2], [10.0, 10.1, 10.2])) == "ahead"
    assert verdict(difference_ci(primenet, [1.0])) == "n/a"


def test_verdicts_of_a_sweep_follow_the_interval():
    results = {
        "hopper": {
            "primenet": _mujoco(500.0, 510.0, 490.0),
            "ahead_of": _mujoco(400.0, 380.0, 420.0),
            "below": _mujoco(600.0, 650.0, 550.0),
            "inside": _mujoco(450.0, 400.0, 520.0),
            "one_seed": _mujoco(100.0),
        }
    }
    records = {r["method"]: r for r in primenet_verdict.compare(results)}
    assert {m: r["verdict"] for m, r in records.items()} == {
        "ahead_of": "ahead",
        "below": "below",
        "inside": "inside",
        "one_seed": "n/a",
    }
    low, high = records["ahead_of"]["ci"]
    assert low > 0 and high > low and records["ahead_of"]["gap"] == pytest.approx(100.0)


def test_driving_reads_each_traffic_level_and_a_compared_primenet_row():
    results = {
        "driving": {
            "lerobot_act": _driving(empty=[10.0, 12.0], dense=[30.0, 40.0]),
            "primenet (bench_driving_small)": _driving(empty=[85.0, 90.0, 80.0], dense=[32.5, 40.0, 25.0]),
        }
    }
    records = primenet_verdict.compare(results)
    assert [(r["column"], r["verdict"]) for r in records] == [
        ("driving empty (success %)", "ahead"),
        ("driving dense (success %)", "inside"),
    ]
    table = primenet_verdict.render("bench_driving_stock", _sweep(results))
    assert "| PrimeNet (bench_driving_small) | 85.0 ± 5.0 | 32.5 ± 7.5 |  |" in table
    assert "| lerobot_act | +74.0 [" in table and "**ahead** (2)" in table
    assert "at commit abc1234, 2026-12-17" in table


def test_a_benchmark_a_method_did_not_run_shows_a_dash():
    results = {
        "a": {"primenet": _mujoco(1.0, 1.0), "bc": _mujoco(2.0, 2.0)},
        "b": {"primenet": _mujoco(1.0, 1.0), "other": _mujoco(1.0, 1.0)},
    }
    assert "| bc | −1 [−1, −1] **below** | – | 0 / 0 / 1 |" in primenet_verdict.render("x", _sweep(results))


def test_a_sweep_without_primenet_is_refused_by_name(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps(_sweep({"a": {"bc": _mujoco(1.0, 1.0)}})))
    with pytest.raises(ValueError, match="no PrimeNet row"):
        primenet_verdict.main([f"--folders=[{tmp_path}]"])
    with pytest.raises(FileNotFoundError, match="tabulate the sweep first"):
        primenet_verdict.main([f"--folders=[{tmp_path / 'missing'}]"])


def test_check_reports_a_stale_verdict(tmp_path):
    (tmp_path / "results.json").write_text(
        json.dumps(_sweep({"a": {"primenet": _mujoco(1.0, 1.5), "bc": _mujoco(2.0, 2.5)}}))
    )
    assert primenet_verdict.main([f"--folders=[{tmp_path}]", "--check=true"]) == 1  # missing
    assert primenet_verdict.main([f"--folders=[{tmp_path}]"]) == 0
    assert primenet_verdict.main([f"--folders=[{tmp_path}]", "--check=true"]) == 0
    (tmp_path / "verdict.md").write_text("hand-edited\n")
    assert primenet_verdict.main([f"--folders=[{tmp_path}]", "--check=true"]) == 1


def test_a_protocol_sweep_is_read_beside_the_paper(tmp_path):
    from lerobot_primenet.bench import paper

    results = {
        "hopper_noisy_velocity": {
            "primenet": _mujoco(1200.0, 1100.0, 1150.0),
            "vanilla_bc": _mujoco(600.0, 650.0, 640.0),
        }
    }
    sweep = _sweep(results)
    assert paper.render("x", sweep) is None  # not at the paper's budget: not set beside it
    sweep["config"]["benchmarks"] = [{"name": "hopper_noisy_velocity", "epochs": 1000}]
    text = paper.render("paper_mujoco", sweep)
    assert "| primenet | 1150 ± 50 (1124 ± 135) |" in text
    assert "| hopper_noisy_velocity | 1.83 | 1.79 | +520 [" in text and "**ahead** (3 vs 3 seeds)" in text
    (tmp_path / "results.json").write_text(json.dumps(sweep))
    assert primenet_verdict.main([f"--folders=[{tmp_path}]"]) == 0
    assert (tmp_path / "reproduction.md").read_text() == paper.render(tmp_path.name, sweep)
    # a sweep of other policies beside this one's rows is not set beside the paper, and its stale page goes
    rows = results["hopper_noisy_velocity"]
    sweep["results"] = {
        "hopper_noisy_velocity": {"act": rows["vanilla_bc"], "primenet (paper_mujoco)": rows["primenet"]}
    }
    assert paper.render("stock", sweep) is None
    (tmp_path / "results.json").write_text(json.dumps(sweep))
    assert primenet_verdict.main([f"--folders=[{tmp_path}]", "--check=true"]) == 1
    assert primenet_verdict.main([f"--folders=[{tmp_path}]"]) == 0
    assert not (tmp_path / "reproduction.md").exists()
    assert primenet_verdict.main([f"--folders=[{tmp_path}]", "--check=true"]) == 0


def test_stock_rows_say_their_framing_and_when_they_are_under_trained():
    from lerobot_primenet.bench.verdict import stock_notes

    config = {
        "steps": 2000,
        "batch_size": 64,
        "benchmarks": [{"name": "b", "frames": 1000, "epochs": None}],
        "methods": [
            {"name": "primenet", "policy_type": "primenet"},
            {"name": "act", "policy_type": "act"},
            {"name": "diffusion_converged", "policy_type": "diffusion", "budget": "converged"},
        ],
    }
    notes = stock_notes(config)
    assert len(notes) == 3 and not any("primenet" in note for note in notes)
    assert notes[0].startswith("act (act): equal gradient steps") and "under-trained" in notes[0]
    assert "until its held-out loss" in notes[1] and "under-trained" not in notes[1]
    config["benchmarks"][0].update(epochs=7000)  # 7000 epochs x 16 batches = 112000 steps
    assert "under-trained" not in stock_notes(config)[0]
    assert stock_notes({**config, "methods": config["methods"][:1]}) == []
    # a time budget's or a stopping rule's steps come from the runs
    config["methods"][2]["early_stopping"] = {"max_steps": 100000}
    config["methods"].append({"name": "act_equal", "policy_type": "act", "budget": "equal_compute"})
    results = {
        "b": {
            "diffusion_converged": {"steps_trained": [40000, 100000]},
            "act_equal": {"steps_trained": [900]},
        }
    }
    _, converged, equal, _ = stock_notes(config, results)
    assert "40000-100000 steps (cap 100000; 1 of 2 runs reached it)" in converged
    assert "under-trained relative to LeRobot's published budget for diffusion (200000 steps)" in converged
    assert "equal training time" in equal and ", 900 steps: under-trained" in equal
    results["b"]["act_equal"]["steps_trained"] = [120000]
    assert "under-trained" not in stock_notes(config, results)[2]


def _nocrash_row(success: list[float], timeout: list[float]) -> dict:
    row = {"seeds": len(success)}
    for level in ("empty", "regular", "dense"):
        for key, values in (("pc_success", success), ("pc_timeout", timeout)):
            row[f"{level}/{key}"] = {
                "mean": float(np.mean(values)),
                "std": seed_std(values),
                "values": values,
            }
    return row


def test_the_papers_nocrash_rows_add_up_to_every_route():
    from lerobot_primenet.bench.paper_nocrash import NOCRASH

    for level, rows in NOCRASH.items():
        assert len(rows) == 8, level
        for method, cells in rows.items():  # success + collision + timeout: all routes, up to rounding
            total = cells["pc_success"][0] + cells["pc_collision"][0] + cells["pc_timeout"][0]
            assert abs(total - 100) < 1.5, (level, method, total)
    assert NOCRASH["dense"]["vanilla_bc"]["pc_timeout"] == (36.1, 14.5)  # the paper's table 2 too
    assert NOCRASH["dense"]["primenet"]["pc_success"] == (49.3, 3.6)


def test_a_paper_recipe_driving_sweep_is_read_beside_the_nocrash_tables(tmp_path):
    from lerobot_primenet.bench import paper_nocrash

    results = {
        "drive": {
            "primenet": _nocrash_row([50.0, 54.0, 52.0], [10.0, 12.0, 11.0]),
            "vanilla_bc": _nocrash_row([30.0, 34.0, 32.0], [36.0, 30.0, 33.0]),
        }
    }
    sweep = _sweep(results)
    bench = {"name": "drive", "env": "urban_driving", "epochs": None, "frames": 100, "suites": []}
    sweep["config"].update(
        benchmarks=[{**bench, "policy_overrides": {"loss": "mse"}}], steps=20000, batch_size=160
    )
    assert paper_nocrash.render("x", sweep) is None  # another recipe: not set beside the paper
    sweep["config"]["benchmarks"] = [
        {**bench, "policy_overrides": {"loss": "l1", "lr_schedule": "plateau_decay"}}
    ]
    text = paper_nocrash.render("paper_driving", sweep)
    assert "capped at 20000 steps at batch 160" in text
    dense = next(line for line in text.splitlines() if line.startswith("| dense |"))
    assert dense.startswith("| dense | 33.0 ± 3.0 (36.1) | -22.0 [")
    assert "**fewer** | -24.1 | +20.0 [" in dense and dense.endswith("**ahead** | +15.2 |")
    assert "| primenet | 52.0 ± 2.0 (49.3 ± 3.6) | 11.0 ± 1.0 (12.0 ± 1.9) | – (39.4 ± 5.0) |" in text
    results["drive"]["primenet"] = _nocrash_row([32.0, 30.0, 34.0], [30.0, 36.0, 33.0])
    dense = next(
        line for line in paper_nocrash.render("x", sweep).splitlines() if line.startswith("| dense |")
    )
    assert "+0.0 [" in dense and "inside" in dense and "**" not in dense
    (tmp_path / "results.json").write_text(json.dumps(sweep))
    assert primenet_verdict.main([f"--folders=[{tmp_path}]"]) == 0
    assert (tmp_path / "reproduction.md").read_text() == paper_nocrash.render(tmp_path.name, sweep)
