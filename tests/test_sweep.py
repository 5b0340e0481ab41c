"""A tiny sweep (2 methods x 1 seed) runs end to end, tabulates, plots, and skips finished runs."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # whole sweeps: recording, training and evaluation runs


def dagger_method(rounds: int, query_budget: int) -> dict:
    """A sweep's DAgger method (BC learner) with this query budget."""
    return {
        "name": "dagger",
        "policy_type": "bc",
        "trainer": "dagger",
        "dagger": {"rounds": rounds, "query_budget": query_budget},
    }


def test_sweep_runs_tabulates_and_resumes(tmp_path, monkeypatch):
    from primenet_test_utils import sweep_runs_in_process

    from lerobot_primenet.bench.config import SweepConfig
    from lerobot_primenet.bench.run import run_command
    from lerobot_primenet.bench.sweep import main, sweep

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
            dagger_method(rounds=1, query_budget=12),
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    sweep_runs_in_process(monkeypatch)
    table = sweep(path, jobs=2)
    # a PrimeNet-family run is also scored acting with its priming module alone
    assert set(table["hopper_po"]) == {"bc", "primenet_middle", "primenet_middle, g alone", "dagger"}
    dagger_log = json.loads(
        (tmp_path / "bench/runs/hopper_po/dagger/seed0/train/dagger_log.json").read_text()
    )
    assert dagger_log["total_queries"] == 12 and len(dagger_log["rounds"]) == 1
    assert table["hopper_po"]["bc"]["seeds"] == 1
    out = tmp_path / "bench"
    assert (out / "table.md").exists() and (out / "returns.png").exists()
    assert "| primenet_middle |" in (out / "table.md").read_text()
    sizes = json.loads((out / "model_sizes.json").read_text())["hopper_po"]
    assert set(sizes) == {"bc", "primenet_middle", "dagger"} and sizes["dagger"] == sizes["bc"]
    assert "| method | hopper_po return | norm. | train s | params |" in (out / "table.md").read_text()
    run = out / "runs/hopper_po/primenet_middle/seed0"
    assert (
        json.loads((run / "train/checkpoints/last/pretrained_model/config.json").read_text())["fusion"]
        == "middle"
    )
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["n_episodes"] == 2 and len(metrics["episode_returns"]) == 2
    # the records name the checkpoint inside the run folder and the software and machine behind them
    trained = json.loads((run / "trained.json").read_text())
    assert trained["checkpoint"] == "train/checkpoints/last/pretrained_model"
    assert all(len(trained["load_average"][k]) == 3 for k in ("start", "end"))
    for record in (trained, metrics):
        versions = record["environment"]["versions"]
        assert {"python", "torch", "numpy", "mujoco", "gymnasium", "lerobot"} <= versions.keys()
        assert record["environment"]["cpu"] and record["environment"]["threads"] >= 1
    assert trained["environment"]["threads"] == 1
    assert str(tmp_path) not in (run / "trained.json").read_text() + (run / "metrics.json").read_text()
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("runs/**/metrics.json")}
    sweep(path, jobs=2)  # nothing left to do: finished runs are not redone
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("runs/**/metrics.json")}
    # --table-only tabulates the finished runs and starts none
    (out / "table.md").unlink()
    main([f"--config={path}", "--table_only=true"])
    assert "| primenet_middle |" in (out / "table.md").read_text()
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("runs/**/metrics.json")}
    # a run whose evaluation was interrupted is evaluated again, not retrained
    (run / "metrics.json").unlink()
    log_stamp = (run / "run.log").stat().st_mtime_ns
    sweep(path, jobs=2)
    assert json.loads((run / "metrics.json").read_text())["train_s"] == metrics["train_s"]
    assert (run / "run.log").stat().st_mtime_ns == log_stamp
    cfg = SweepConfig.load(path)
    assert run_command(path, "hopper_po", "bc", 0)[-3:] == [
        "--benchmark=hopper_po",
        "--method=bc",
        "--seed=0",
    ]
    elsewhere = run_command(path, "hopper_po", "bc", 0, out=tmp_path / "other")
    assert elsewhere[-4] == f"--out={tmp_path / 'other'}"
    assert SweepConfig.load(path, tmp_path / "other").out == str(tmp_path / "other")
    assert cfg.method("bc").policy_type == "bc"

    # the copycat diagnostics over the sweep's runs (fast_train and DAgger checkpoints alike)
    from lerobot_primenet.bench import copycat_diagnostics

    text = copycat_diagnostics.main([f"--config={path}", "--samples=16", f"--results={tmp_path / 'diag'}"])
    assert all(f"| {name} | 1 |" in text for name in ("bc", "primenet_middle", "dagger"))
    report = json.loads((out / "diagnostics/hopper_po/primenet_middle/seed0.json").read_text())
    assert report["samples"] == 16 and "dozeta_effect" in report
    assert (tmp_path / "diag/table.md").read_text() == text + "\n"
    # a report made on another number of windows is redone, so the table never mixes sample counts
    # (this time from the command line, as `python eval/copycat_diagnostics.py ...` gives it)
    monkeypatch.setattr(
        sys, "argv", ["x", f"--config={path}", "--samples=24", f"--results={tmp_path / 'diag'}"]
    )
    copycat_diagnostics.main()
    report = json.loads((out / "diagnostics/hopper_po/primenet_middle/seed0.json").read_text())
    assert report["samples"] == 24
    # a report made before the diagnostics' last new measurement is redone where its checkpoint is here
    saved = out / "diagnostics/hopper_po/primenet_middle/seed0.json"
    saved.write_text(json.dumps({**report, "diagnostics_version": 1, "dozeta_effect": -1.0}))
    copycat_diagnostics.main([f"--config={path}", "--samples=24", f"--results={tmp_path / 'diag'}"])
    assert json.loads(saved.read_text()) == report
    # a run still training (no metrics.json yet) is left out: its last checkpoint is not its final one
    dagger_metrics = out / "runs/hopper_po/dagger/seed0/metrics.json"
    dagger_metrics.rename(tmp_path / "dagger_metrics.json")
    text = copycat_diagnostics.main([f"--config={path}", "--samples=24", f"--results={tmp_path / 'diag'}"])
    assert "| bc | 1 |" in text and "| dagger |" not in text
    (tmp_path / "dagger_metrics.json").rename(dagger_metrics)
    # the collapse check reads the same checkpoints: a trained policy's actions vary with its input
    from lerobot_primenet.bench import action_spread

    text = action_spread.main([f"--config={path}", "--samples=16", f"--results={tmp_path / 'spread'}"])
    spread = json.loads((tmp_path / "spread/results.json").read_text())["results"]["hopper_po"]
    assert set(spread) == {"bc", "primenet_middle", "dagger"} and "| hopper_po | bc | 0 |" in text
    assert all(0 < v < 10 for runs in spread.values() for r in runs.values() for v in r["spread_per_dim"])
    # without the checkpoint (they are not committed) it refuses, rather than drop the row from the table
    shutil.rmtree(out / "runs/hopper_po/bc/seed0/train")
    # ... and kept as it is where the checkpoint is gone
    saved = out / "diagnostics/hopper_po/bc/seed0.json"
    old_report = {**json.loads(saved.read_text()), "diagnostics_version": 1}
    saved.write_text(json.dumps(old_report))
    copycat_diagnostics.main([f"--config={path}", "--samples=24", f"--results={tmp_path / 'diag'}"])
    assert json.loads(saved.read_text()) == old_report
    table_before = (tmp_path / "diag/table.md").read_text()
    with pytest.raises(SystemExit, match="made on 24 windows"):
        copycat_diagnostics.main([f"--config={path}", "--samples=32", f"--results={tmp_path / 'diag'}"])
    assert (tmp_path / "diag/table.md").read_text() == table_before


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
                "env_options": {"signals": "heads", "frame_height": 40},  # recorded and evaluated so
                "suites": ["empty", "dense"],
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
    policy_config = json.loads((run / "train/checkpoints/last/pretrained_model/config.json").read_text())
    assert policy_config["n_obs_steps"] == 7
    assert policy_config["input_features"]["observation.images.top"]["shape"] == [1, 40, 128]
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["levels"]["dense"]["n_episodes"] == 2
    text = (tmp_path / "bench/table.md").read_text()
    assert (
        "empty success % | timeout % | collision % | off-road % | progress % | red lights / route" in text
        and "| primenet |" in text
    )


def test_driving_table_counts_red_lights_per_route_and_reads_older_results():
    """Success does not count red lights (NoCrash's rule), so the table gives them their own column,
    derived from each level's total; an entry tabulated before that column shows a dash, not an error."""
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig
    from lerobot_primenet.bench.report import render_suite_table, suite_entry

    bench = Benchmark(name="driving", env="urban_driving", suites=["empty"])
    cfg = SweepConfig(benchmarks=[bench], methods=[Method("bc", "bc"), Method("old", "bc")], seeds=[0, 1])

    def run(violations: int) -> dict:
        level = {
            "pc_success": 50.0,
            "pc_timeout": 0.0,
            "pc_collision": 0.0,
            "pc_off_road": 50.0,
            "progress": 75.0,
            "red_light_violations": violations,
            "n_episodes": 4,
        }
        return {"train_s": 1.0, "levels": {"empty": level}}

    entry = suite_entry(bench, [run(2), run(6)])
    assert entry["empty/red_lights_per_route"] == {"mean": 1.0, "std": 2**0.5 / 2, "values": [0.5, 1.5]}
    old = {k: v for k, v in entry.items() if k != "empty/red_lights_per_route"}
    text = render_suite_table(cfg, bench, {"bc": entry, "old": old})
    assert "| bc | 50 ± 0 | 0 | 0 | 50 | 75 | 1.00 | 1 |" in text
    assert "| old | 50 ± 0 | 0 | 0 | 50 | 75 | – | 1 |" in text
    assert f"({cfg.steps} steps, batch {cfg.batch_size})" in text
    long = Benchmark(name="driving_long", env="urban_driving", suites=["empty"], frames=100, epochs=3)
    text = render_suite_table(cfg, long, {"bc": entry})
    assert f"(3 epochs = {3 * -(-100 // cfg.batch_size)} steps, batch {cfg.batch_size})" in text


def test_table_splits_wide_sweeps_and_flags_entries_with_missing_seeds():
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig
    from lerobot_primenet.bench.report import render_table

    names = ["a", "b", "c"]
    cfg = SweepConfig(
        benchmarks=[Benchmark(name=n) for n in names], methods=[Method("bc", "bc")], seeds=[0, 1, 2]
    )
    entry = {"return_mean": 100.0, "return_std": 5.0, "train_s_mean": 9.0}
    table = {n: {"bc": {**entry, "seeds": 3 if n != "c" else 1}} for n in names}
    text = render_table(cfg, table)
    headers = [line for line in text.splitlines() if line.startswith("| method |")]
    assert headers == [
        "| method | a return | norm. | train s | b return | norm. | train s |",
        "| method | c return | norm. | train s |",
    ]
    assert "Incomplete (mean over the finished seeds only): bc on c (1 of 3 seeds)." in text
    assert "Incomplete" not in render_table(cfg, {n: {"bc": {**entry, "seeds": 3}} for n in names})
    assert "Not run yet: c." in render_table(cfg, {n: table[n] for n in ["a", "b"]})
    two_methods = SweepConfig(benchmarks=cfg.benchmarks, methods=[Method("bc", "bc"), Method("fca", "fca")])
    assert "Not run yet on a: fca." in render_table(two_methods, table)
    # a model size, where the sweep has one, gets a column in its benchmark's table only
    sized = {**table, "c": {"bc": {**entry, "seeds": 3, "parameters": 12345}}}
    text = render_table(cfg, sized)
    assert "| method | c return | norm. | train s | params |" in text and "| 12,345 |" in text
    assert "| method | a return | norm. | train s | b return | norm. | train s |" in text


def test_every_shipped_sweep_config_builds_its_policy_configs():
    """A typo in a shipped config (an unknown method field, a policy option that does not exist) fails
    here, not hours into a benchmark."""
    import dataclasses

    import draccus
    import lerobot.policies  # noqa: F401  (registers the stock policy types)
    import pytest
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_primenet  # noqa: F401  (registers the plugin's policy types)
    from lerobot_primenet.bench.config import SweepConfig
    from lerobot_primenet.bench.run import dagger_command
    from lerobot_primenet.dagger import DAggerArgs, check_budget

    configs = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.json"))
    assert configs
    for path in configs:
        cfg = SweepConfig.load(path)
        assert len({b.name for b in cfg.benchmarks}) == len(cfg.benchmarks), path.name
        assert len({m.name for m in cfg.methods}) == len(cfg.methods), path.name
        assert len(cfg.seeds) >= 2 and cfg.steps > 0 and cfg.eval_episodes > 0, path.name
        for bench in cfg.benchmarks:
            for method in cfg.methods:
                assert method.trainer in ("fast_train", "dagger"), (path.name, method.name)
                if method.policy_type == "diffusion":
                    pytest.importorskip("diffusers")
                config_class = PreTrainedConfig.get_choice_class(method.policy_type)
                overrides = {**bench.policy_overrides, **method.overrides}
                fields = {f.name for f in dataclasses.fields(config_class)}
                unknown = set(overrides) - fields
                assert not unknown, f"{path.name}: {method.name} sets unknown options {sorted(unknown)}"
                config_class(**overrides)
                env_class = type(bench.env_config())
                unknown = set(method.env_overrides) - {f.name for f in dataclasses.fields(env_class)}
                assert not unknown, f"{path.name}: {method.name} sets unknown env options {sorted(unknown)}"
                if method.trainer == "dagger":  # the command the sweep runs passes DAgger's own checks
                    command, _ = dagger_command(cfg, bench, method, 0, Path("demos"), overrides, Path("run"))
                    check_budget(draccus.parse(DAggerArgs, args=command[3:]))


def test_compare_with_adds_the_rows_of_a_sweep_with_the_same_settings(tmp_path):
    import pytest

    from lerobot_primenet.bench.config import Benchmark, Method, Reference, SweepConfig, run_dir
    from lerobot_primenet.bench.report import aggregate

    def finish(cfg, method, returns):
        for seed, value in zip(cfg.seeds, returns, strict=True):
            run = run_dir(cfg, "hopper", method, seed)
            run.mkdir(parents=True)
            metrics = {"avg_return": value, "pc_success": 0.0, "train_s": 1.0}
            (run / "metrics.json").write_text(json.dumps(metrics))

    benches = [Benchmark(name="hopper"), Benchmark(name="cheetah", task="HalfCheetah-v5")]
    plugin = SweepConfig(
        benchmarks=benches,
        methods=[Method("bc", "bc"), Method("primenet", "primenet")],
        out=str(tmp_path / "plugin"),
        seeds=[0, 1],
    )
    finish(plugin, "bc", [100.0, 200.0])
    finish(plugin, "primenet", [300.0, 500.0])
    aggregate(plugin)
    stock = SweepConfig(
        benchmarks=benches,
        methods=[Method("act", "act")],
        out=str(tmp_path / "stock"),
        seeds=[0, 1],
        compare_with=Reference(str(tmp_path / "plugin"), ["primenet"]),
    )
    finish(stock, "act", [10.0, 30.0])
    aggregate(stock)
    text = (tmp_path / "stock/table.md").read_text()
    # std over seeds with ddof=1: |a - b| / sqrt(2) for two seeds
    assert "| act | 20 ± 14 |" in text and "| primenet (plugin) | 400 ± 141 |" in text
    assert "| bc" not in text  # only the methods asked for
    assert "Not run yet: cheetah." in text  # borrowed rows do not make a benchmark look run
    # a sweep with other settings, or a method it does not have, is refused rather than compared
    stock.steps = 5
    with pytest.raises(ValueError, match="steps"):
        aggregate(stock)
    stock.steps = plugin.steps
    stock.compare_with = Reference(str(tmp_path / "plugin"), ["fca"])
    with pytest.raises(ValueError, match="fca"):
        aggregate(stock)


def test_runs_started_side_by_side_record_the_benchmark_dataset_once(tmp_path, monkeypatch):
    """Two one-run commands on one benchmark (parallel lanes, a cluster array) must not both record:
    the second one waits for the first one's dataset instead of deleting its half-written folder."""
    import threading
    import time

    from lerobot_primenet.bench import run as run_module
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig

    recordings = []

    def slow_recording(bench, method, root, frames, seed):
        recordings.append(root)
        time.sleep(0.3)
        root.mkdir()

    monkeypatch.setattr(run_module, "_record_benchmark", slow_recording)
    cfg = SweepConfig(benchmarks=[Benchmark(name="hopper_po")], methods=[], out=str(tmp_path / "bench"))
    bench, method = cfg.benchmarks[0], Method(name="bc", policy_type="bc")
    roots = []
    threads = [
        threading.Thread(target=lambda: roots.append(run_module.prepare_dataset(cfg, bench, method)))
        for _ in range(2)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(recordings) == 1 and roots == [recordings[0]] * 2 and recordings[0].is_dir()


def test_each_observation_layout_gets_a_dataset_of_its_own():
    import pytest

    from lerobot_primenet.bench.config import Benchmark, Method, dataset_name

    bench = Benchmark(name="driving", env="urban_driving")
    assert dataset_name(bench, Method(name="bc", policy_type="bc")) == "driving"
    stock = Method(name="act", policy_type="act", env_overrides={"image_channels": 3, "blank_state": True})
    assert dataset_name(bench, stock) == "driving__blank_state=true__image_channels=3"
    keys = Method(name="act", policy_type="act", observation_keys=["agent_pos", "environment_state"])
    assert dataset_name(Benchmark(name="hopper"), keys) == "hopper__agent_pos+environment_state"
    with pytest.raises(ValueError, match="env_overrides are not supported with the dagger trainer"):
        Method(name="d", policy_type="bc", trainer="dagger", env_overrides={"image_channels": 3})


def test_action_spread_is_zero_for_a_constant_policy_and_one_for_the_demonstrator():
    import torch

    from lerobot_primenet.bench.action_spread import action_spread

    demonstrated = torch.randn(64, 2, generator=torch.Generator().manual_seed(0))
    assert action_spread(torch.tensor([[0.0, 0.063]]).repeat(64, 1), demonstrated) == [0.0, 0.0]
    assert action_spread(demonstrated, demonstrated) == pytest.approx([1.0, 1.0])
    assert action_spread(demonstrated * torch.tensor([0.5, 2.0]), demonstrated) == pytest.approx([0.5, 2.0])


def test_protocol_sweep_evaluates_during_training_and_scores_the_last_evaluations(tmp_path, monkeypatch):
    """Epoch budget, evaluation points, last-k score, learning curves, a method's own seeds and DAgger's
    per-pass epochs, on a tiny benchmark."""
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
        "benchmarks": [
            {
                "name": "hopper_nv",
                "task": "Hopper-v5",
                "pomdp": "noisy_velocity",
                "frames": 40,
                "episode_length": 10,
                "demonstrator": "random",
                "epochs": 3,
                "policy_overrides": {"optimizer_grad_clip_norm": 0.0},
                "method_overrides": {"bc": {"optimizer_lr": 0.001}},
            }
        ],
        "methods": [
            {"name": "bc", "policy_type": "bc", "seeds": [0, 1]},
            dagger_method(rounds=2, query_budget=10),
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    table = sweep(path, jobs=2)
    run = tmp_path / "bench/runs/hopper_nv/bc/seed0"
    evaluations = json.loads((run / "evaluations.json").read_text())
    assert [e["step"] for e in evaluations] == [3, 6, 9]  # 3 epochs x ceil(40 / 16) batches
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["avg_return"] == pytest.approx(
        (evaluations[1]["avg_return"] + evaluations[2]["avg_return"]) / 2
    )
    assert metrics["final_return"] == evaluations[2]["avg_return"] and len(metrics["curve"]) == 3
    assert sorted(p.name for p in (run / "train/checkpoints").iterdir()) == ["000009", "last"]
    train_config = json.loads((run / "train/checkpoints/last/pretrained_model/train_config.json").read_text())
    assert train_config["optimizer"]["grad_clip_norm"] == 0.0 and train_config["optimizer"]["lr"] == 0.001
    assert train_config["scheduler"]["type"] == "linear_decay"
    assert table["hopper_nv"]["bc"]["seeds"] == 2 and set(table["hopper_nv"]["bc"]["curves"]) == {"0", "1"}
    dagger_log = json.loads(
        (tmp_path / "bench/runs/hopper_nv/dagger/seed0/train/dagger_log.json").read_text()
    )
    assert [p["epochs"] for p in dagger_log["passes"]] == [1, 1, 1]  # 3 epochs over 3 passes
    dagger = json.loads((tmp_path / "bench/runs/hopper_nv/dagger/seed0/metrics.json").read_text())
    assert dagger["n_episodes"] == 4  # its one checkpoint gets the episodes of the last 2 evaluations
    text = (tmp_path / "bench/table.md").read_text()
    assert "score = mean of the last 2 of 3 evaluations" in text and "3 epochs = 9 steps" in text
    assert "| hopper_nv | random |" in text and (tmp_path / "bench/curves.png").exists()


def test_the_headroom_reads_vanilla_bc_from_the_compared_sweep_where_the_sweep_has_none():
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig, row_name
    from lerobot_primenet.bench.report import expert_return, render_table

    rows = {"act": {}, "vanilla_bc (paper)": {}}
    assert row_name(rows, "vanilla_bc") == "vanilla_bc (paper)" and row_name(rows, "act") == "act"
    assert row_name(rows, "dagger") is None
    bench = Benchmark(name="hopper", demonstrator="shipped", expert="Hopper-v5")
    cfg = SweepConfig(benchmarks=[bench], methods=[Method("act", "act")], seeds=[0, 1])
    expert = expert_return(bench.expert_name)
    entry = {"return_mean": expert / 2, "return_std": 1.0, "train_s_mean": 1.0, "seeds": 2}
    text = render_table(cfg, {"hopper": {"act": entry, "vanilla_bc (paper)": entry}})
    assert f"| hopper | Hopper-v5 | {expert:.0f} | 0.50 | – |" in text
