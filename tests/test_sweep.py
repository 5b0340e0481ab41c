"""A tiny sweep (2 methods x 1 seed) runs end to end, tabulates, plots, and skips finished runs."""

from __future__ import annotations

import json


def test_sweep_runs_tabulates_and_resumes(tmp_path):
    from lerobot_primenet.bench.sweep import SweepConfig, run_command, sweep

    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 5,
        "batch_size": 16,
        "eval_episodes": 2,
        "eval_batch_size": 2,
        "benchmarks": [
            {
                "name": "hopper_po",
                "task": "Hopper-v5",
                "pomdp": "positions_only",
                "frames": 120,
                "episode_length": 15,
                "demonstrator": "random",
            }
        ],
        "methods": [
            {"name": "bc", "policy_type": "bc"},
            {"name": "primenet_middle", "policy_type": "primenet", "overrides": {"fusion": "middle"}},
            {
                "name": "dagger",
                "policy_type": "bc",
                "trainer": "dagger",
                "dagger": {"rounds": 1, "query_budget": 12},
            },
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    table = sweep(path, jobs=2)
    assert set(table["hopper_po"]) == {"bc", "primenet_middle", "dagger"}
    dagger_log = json.loads(
        (tmp_path / "bench/runs/hopper_po/dagger/seed0/train/dagger_log.json").read_text()
    )
    assert dagger_log["total_queries"] == 12 and len(dagger_log["rounds"]) == 1
    assert table["hopper_po"]["bc"]["seeds"] == 1
    out = tmp_path / "bench"
    assert (out / "table.md").exists() and (out / "returns.png").exists()
    assert "| primenet_middle |" in (out / "table.md").read_text()
    run = out / "runs/hopper_po/primenet_middle/seed0"
    assert (
        json.loads((run / "train/checkpoints/last/pretrained_model/config.json").read_text())["fusion"]
        == "middle"
    )
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["n_episodes"] == 2 and len(metrics["episode_returns"]) == 2
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("runs/**/metrics.json")}
    sweep(path, jobs=2)  # nothing left to do: finished runs are not redone
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("runs/**/metrics.json")}
    cfg = SweepConfig.load(path)
    assert run_command(path, "hopper_po", "bc", 0)[-4:] == ["--run", "hopper_po", "bc", "0"]
    elsewhere = run_command(path, "hopper_po", "bc", 0, out=tmp_path / "other")
    assert elsewhere[-6:-4] == ["--out", str(tmp_path / "other")]
    assert SweepConfig.load(path, tmp_path / "other").out == str(tmp_path / "other")
    assert cfg.method("bc").policy_type == "bc"


def test_driving_sweep_reports_nocrash_metrics_per_traffic_level(tmp_path):
    import pytest

    pytest.importorskip("highway_env")
    from lerobot_primenet.bench.sweep import sweep

    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 3,
        "batch_size": 4,
        "eval_episodes": 2,
        "eval_batch_size": 2,
        "benchmarks": [
            {
                "name": "driving",
                "env": "urban_driving",
                "frames": 40,
                "episode_length": 10,
                "demonstrator": "rule",
                "dart_noise_std": 0.4,
                "dart_noise_fraction": 0.1,
                "policy_overrides": {"n_obs_steps": 7},
                "traffic_levels": ["empty", "dense"],
            }
        ],
        "methods": [{"name": "primenet", "policy_type": "primenet"}],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    table = sweep(path, jobs=1)
    entry = table["driving"]["primenet"]
    # 2 s routes cannot be finished: every route is a timeout, at both levels
    assert entry["empty/pc_timeout"]["mean"] == 100.0 and entry["dense/pc_success"]["mean"] == 0.0
    run = tmp_path / "bench/runs/driving/primenet/seed0"
    assert (
        json.loads((run / "train/checkpoints/last/pretrained_model/config.json").read_text())["n_obs_steps"]
        == 7
    )
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["levels"]["dense"]["n_episodes"] == 2
    text = (tmp_path / "bench/table.md").read_text()
    assert (
        "empty success % | timeout % | collision % | off-road % | progress %" in text
        and "| primenet |" in text
    )
