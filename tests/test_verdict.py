"""The PrimeNet verdict (eval/primenet_verdict.py): the "ahead / inside / below" rule on hand-made sweep
results, and the committed verdict.md files equal to what their results.json give."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "eval"))

import primenet_verdict  # noqa: E402


def _mujoco(mean: float, std: float, seeds: int = 3) -> dict:
    return {"seeds": seeds, "return_mean": mean, "return_std": std}


def _driving(seeds: int = 3, **levels: tuple[float, float]) -> dict:
    return {"seeds": seeds, **{f"{lv}/pc_success": {"mean": m, "std": s} for lv, (m, s) in levels.items()}}


def _sweep(results: dict) -> dict:
    return {
        "command": "python -m lerobot_primenet.bench.sweep x.json",
        "commit": "abc1234",
        "date": "2026-12-17",
        "config": {"methods": []},
        "results": results,
    }


def test_gap_beyond_the_sum_of_stds_is_a_win_or_a_loss_and_a_tie_is_inside():
    results = {
        "hopper": {
            "primenet": _mujoco(500.0, 10.0),
            "ahead_of": _mujoco(400.0, 20.0),  # gap 100 > 30
            "below": _mujoco(600.0, 50.0),  # gap -100 > 60
            "inside": _mujoco(450.0, 45.0),  # gap 50 < 55
            "tie": _mujoco(470.0, 20.0),  # gap 30 == 30: inside
        }
    }
    verdicts = {r["method"]: r["verdict"] for r in primenet_verdict.compare(results)}
    assert verdicts == {"ahead_of": "ahead", "below": "below", "inside": "inside", "tie": "inside"}


def test_driving_reads_each_traffic_level_and_a_compared_primenet_row():
    results = {
        "driving": {
            "lerobot_act": _driving(seeds=1, empty=(10.0, 0.0), dense=(30.0, 5.0)),
            "primenet (bench_driving_small)": _driving(empty=(85.0, 15.0), dense=(32.5, 7.5)),
        }
    }
    records = primenet_verdict.compare(results)
    assert [(r["column"], r["verdict"]) for r in records] == [
        ("driving empty (success %)", "ahead"),
        ("driving dense (success %)", "inside"),
    ]
    table = primenet_verdict.render("bench_driving_stock", _sweep(results))
    assert "| PrimeNet (bench_driving_small) | 85.0 ± 15.0 | 32.5 ± 7.5 | |" in table
    assert "| lerobot_act | +75.0 **ahead** (1) | +2.5 inside (1) | 1 / 1 / 0 |" in table
    assert "at commit abc1234, 2026-12-17" in table


def test_a_benchmark_a_method_did_not_run_shows_a_dash():
    results = {
        "a": {"primenet": _mujoco(1.0, 0.0), "bc": _mujoco(2.0, 0.0)},
        "b": {"primenet": _mujoco(1.0, 0.0), "other": _mujoco(1.0, 0.0)},
    }
    assert "| bc | −1 **below** | – | 0 / 0 / 1 |" in primenet_verdict.render("x", _sweep(results))


def test_a_sweep_without_primenet_is_refused_by_name(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps(_sweep({"a": {"bc": _mujoco(1.0, 0.0)}})))
    with pytest.raises(ValueError, match="no PrimeNet row"):
        primenet_verdict.main([str(tmp_path)])
    with pytest.raises(FileNotFoundError, match="tabulate the sweep first"):
        primenet_verdict.main([str(tmp_path / "missing")])


def test_check_reports_a_stale_verdict(tmp_path):
    (tmp_path / "results.json").write_text(
        json.dumps(_sweep({"a": {"primenet": _mujoco(1.0, 0.0), "bc": _mujoco(2.0, 0.0)}}))
    )
    assert primenet_verdict.main([str(tmp_path), "--check"]) == 1  # missing
    assert primenet_verdict.main([str(tmp_path)]) == 0
    assert primenet_verdict.main([str(tmp_path), "--check"]) == 0
    (tmp_path / "verdict.md").write_text("hand-edited\n")
    assert primenet_verdict.main([str(tmp_path), "--check"]) == 1


def test_committed_verdicts_match_their_results():
    assert primenet_verdict.folders_with_primenet(), "no sweep results with a PrimeNet row are committed"
    assert primenet_verdict.main(["--all", "--check"]) == 0, "run python eval/primenet_verdict.py --all"
