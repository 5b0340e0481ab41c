"""A run's final training loss from its committed run.log, and the rows it marks as diverged."""

from __future__ import annotations

import math

from lerobot_primenet.bench.training_log import diverged_note, diverged_rows, final_training_loss

PROGRESS = "fast_train:  50%|#####     | 10/20 [00:01<00:01, 9.9it/s, loss=0.5]\r" * 3


def summary(loss, **extra) -> str:
    return str({"steps": 20, "resumed_from_step": 0, "seconds": 1.0, "final_loss": loss, **extra})


def test_the_last_summary_of_a_resumed_run_is_its_end_and_a_cut_line_is_skipped(tmp_path):
    log = tmp_path / "run.log"
    log.write_text(
        "\n".join(
            ["warning", PROGRESS, summary(9.0), PROGRESS, summary(0.25, bc_loss=0.2), "{'steps': 20, 'fin"]
        )
    )
    assert final_training_loss(log) == 0.25
    log.write_text('{"pass": 0, "steps": 4}\n')  # DAgger's own log has no fast_train summary
    assert final_training_loss(log) is None
    assert final_training_loss(tmp_path / "missing.log") is None


def test_a_row_far_above_vanilla_bcs_loss_or_not_finite_is_diverged_and_a_working_one_is_not():
    table = {
        "drive": {
            "vanilla_bc": {"final_losses": [0.05, 0.07]},
            "primenet": {"final_losses": [0.3, 0.35]},  # two outputs' losses: a few times BC's
            "fca": {"final_losses": [5912.0, None]},
            "stock": {"final_losses": [math.nan]},
            "dagger": {},  # no loss in its log: not judged
        },
        "hop": {"fca": {"final_losses": [-0.08]}},  # no BC row to compare with, finite: not judged
    }
    assert [(r["benchmark"], r["method"]) for r in diverged_rows(table)] == [
        ("drive", "fca"),
        ("drive", "stock"),
    ]
    (note,) = diverged_note(table)
    assert "fca on drive (final training loss 5912 against vanilla_bc's 0.06)" in note
    assert diverged_note({"drive": {k: table["drive"][k] for k in ("vanilla_bc", "primenet")}}) == []
    # a stock sweep's BC row is the one taken from the sweep it is compared with
    stock = {"drive": {"vanilla_bc (paper)": {"final_losses": [0.05]}, "act": {"final_losses": [9.0]}}}
    assert [r["method"] for r in diverged_rows(stock)] == ["act"]


def test_the_sweep_table_names_a_diverged_row():
    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig
    from lerobot_primenet.bench.report import render_table

    cfg = SweepConfig(
        benchmarks=[Benchmark(name="a")], methods=[Method("vanilla_bc", "bc"), Method("fca", "fca")]
    )
    entry = {"return_mean": 100.0, "return_std": 5.0, "train_s_mean": 9.0, "seeds": 3}
    table = {"a": {"vanilla_bc": {**entry, "final_losses": [0.1]}, "fca": {**entry, "final_losses": [50.0]}}}
    assert "Training diverged" in render_table(cfg, table) and "fca on a" in render_table(cfg, table)
    table["a"]["fca"]["final_losses"] = [0.2]
    assert "Training diverged" not in render_table(cfg, table)


def test_the_sweep_keeps_final_losses_of_the_plugins_methods_only(tmp_path):
    """A stock policy's loss is its own objective (VQ-BeT's is in the thousands when it trains well), so
    only the plugin's rows carry a final loss to compare with BC's."""
    import json

    from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig, run_dir
    from lerobot_primenet.bench.report import aggregate

    cfg = SweepConfig(
        benchmarks=[Benchmark(name="hop")],
        methods=[Method("vanilla_bc", "bc"), Method("vqbet", "vqbet")],
        out=str(tmp_path),
        seeds=[0],
    )
    for method, loss in (("vanilla_bc", 0.05), ("vqbet", 1200.0)):
        run = run_dir(cfg, "hop", method, 0)
        run.mkdir(parents=True)
        (run / "metrics.json").write_text(json.dumps({"avg_return": 1.0, "pc_success": 0.0, "train_s": 1.0}))
        (run / "run.log").write_text(summary(loss) + "\n")
    table = aggregate(cfg)
    assert table["hop"]["vanilla_bc"]["final_losses"] == [0.05]
    assert "final_losses" not in table["hop"]["vqbet"]
    assert "Training diverged" not in (tmp_path / "table.md").read_text()
