"""The generated pages are what the committed result files give: README.md and docs/ (update_readme), the
experts table (the shipped cards) and every sweep's verdict. Each script's ``main`` runs from the
repository root, in this process."""

from __future__ import annotations

import importlib
import json
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def script_main(script: str):
    """The ``main`` of ``eval/<script>.py`` or of a package module."""
    if script.endswith(".py"):
        return runpy.run_path(str(REPO / script))["main"]
    return importlib.import_module(script).main


@pytest.mark.parametrize(
    "script, args",
    [
        ("eval/update_readme.py", ["--check=true"]),
        ("eval/experts_table.py", ["--check=true"]),
        ("lerobot_primenet.bench.verdict", ["--all=true", "--check=true"]),
    ],
    ids=["readme_and_docs", "experts_table", "verdicts"],
)
def test_generated_pages_match_the_committed_results(script, args, monkeypatch, capsys):
    monkeypatch.chdir(REPO)  # as a user runs them: from the repository root
    code = script_main(script)(args)
    out = capsys.readouterr()
    assert code == 0, f"stale pages; rerun without --check=true:\n{out.out}{out.err}"


def test_every_sweep_has_its_results_page():
    from lerobot_primenet.bench.verdict import is_sweep

    results = {
        p.parent.name
        for p in (REPO / "eval/results").glob("*/results.json")
        if is_sweep(json.loads(p.read_text()))
    }
    pages = {p.stem for p in (REPO / "docs/results").glob("*.md")}
    assert not results - pages, f"sweeps without a page in docs/results/: {sorted(results - pages)}"


def test_the_readme_headline_leads_with_the_paper_protocol(tmp_path):
    """PrimeNet - BC at the paper's protocol beside the paper's ratio, where the sweep has run; a sweep of
    the same tasks at another budget is not set beside the paper."""
    headline = runpy.run_path(str(REPO / "eval/update_readme.py"))["paper_headline"]
    assert "is pending" in headline(tmp_path)[0]

    def row(values):
        return {"returns": values, "return_mean": sum(values) / 3, "seeds": 3, "commits": ["abc1234"]}

    sweep = {
        "command": "python -m lerobot_primenet.bench.sweep --config=configs/paper_mujoco.json",
        "config": {
            "methods": [{"name": "primenet"}, {"name": "vanilla_bc"}],
            "benchmarks": [{"name": "hopper_noisy_velocity", "epochs": 1000}],
        },
        "results": {
            "hopper_noisy_velocity": {
                "primenet": row([1200.0, 1250.0, 1300.0]),
                "vanilla_bc": row([600.0, 650.0, 700.0]),
            }
        },
    }
    (tmp_path / "paper_mujoco").mkdir()
    (tmp_path / "paper_mujoco/results.json").write_text(json.dumps(sweep))
    text = "\n".join(headline(tmp_path))
    assert "runs at commit(s) abc1234" in text
    assert "| hopper_noisy_velocity | 1.92 | 1.79 | +600 [" in text and "**ahead** (3 vs 3 seeds)" in text
    sweep["config"]["benchmarks"][0]["epochs"] = 10  # a short-budget sweep of the same column
    (tmp_path / "paper_mujoco/results.json").write_text(json.dumps(sweep))
    assert "is pending" in headline(tmp_path)[0]


def test_the_readme_stock_table_gives_each_rows_framing_gap_and_compute(tmp_path):
    """One line per stock row with finished runs, the fair framings first: its gap to PrimeNet with the
    interval (one column), its steps beside LeRobot's published budget and its training time beside
    PrimeNet's; a row not run yet is left out."""
    stock_headline = runpy.run_path(str(REPO / "eval/update_readme.py"))["stock_headline"]
    assert stock_headline(tmp_path) == "No stock LeRobot row has finished a run yet."

    def row(values, train_s, **extra):
        return {"returns": values, "return_mean": sum(values) / len(values), "return_std": 1.0,
                "seeds": len(values), "train_s_mean": train_s, **extra}  # fmt: skip

    def write(name, methods, rows, benchmarks, more_columns=()):
        sweep = {"config": {"steps": 2000, "batch_size": 64, "benchmarks": benchmarks, "methods": methods},
                 "results": {"hopper": rows, **{column: rows for column in more_columns}}}  # fmt: skip
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(sweep))

    write(
        "anchors",
        [
            {"name": "primenet", "policy_type": "primenet"},
            {"name": "act_equal", "policy_type": "act", "budget": "equal_compute"},
            {"name": "act_converged", "policy_type": "act", "budget": "converged"},
        ],
        {
            "primenet": row([1500.0, 1600.0, 1700.0], 3000.0),
            "act_equal": row(
                [500.0, 600.0, 700.0], 3100.0, steps_trained=[70000, 75000, 72000], parameters=1234
            ),
        },
        [{"name": "hopper", "frames": 1000}],
    )
    write(
        "short",
        [{"name": "primenet", "policy_type": "primenet"}, {"name": "act", "policy_type": "act"}],
        {"primenet": row([1.0, 2.0], 90.0), "act": row([1.0, 2.0], 600.0)},
        [{"name": "hopper", "frames": 128000}],
    )
    write(
        "two_columns",
        [{"name": "primenet", "policy_type": "primenet"}, {"name": "act", "policy_type": "act"}],
        {"primenet": row([1500.0, 1600.0, 1700.0], 90.0), "act": row([500.0, 600.0], 600.0)},
        [{"name": "hopper", "frames": 128000}, {"name": "walker", "frames": 128000}],
        more_columns=["walker"],
    )
    lines = [line for line in stock_headline(tmp_path).splitlines() if line.startswith("| [`")]
    assert len(lines) == 3 and "act_converged" not in "".join(lines)
    anchors, short, two_columns = (
        [line for line in lines if f"[`{name}`]" in line][0] for name in ("anchors", "short", "two_columns")
    )
    assert "| 2 / 0 / 0 of 2 columns (2) |" in two_columns  # a row with fewer seeds says so
    assert (
        "| act_equal | equal training time" in anchors and "| +1000 [" in anchors and "**ahead**" in anchors
    )
    assert "| 70000-75000 (LeRobot's: 100000): under-trained | 3100 (3000) | 1,234 |" in anchors
    assert "| act | equal gradient steps" in short and " inside |" in short
    assert "| 2000 (LeRobot's: 100000): under-trained | 600 (90) |" in short


def test_the_readme_metaworld_table_gives_each_task_against_bc_and_the_stock_rows(tmp_path):
    """Per MetaWorld task: the scripted demonstrator's success, PrimeNet's, and PrimeNet's gap to vanilla
    BC, key-input-only and each stock row with its interval; "pending" before any run."""
    headline = runpy.run_path(str(REPO / "eval/update_readme.py"))["metaworld_headline"]
    assert "pending" in headline(tmp_path)[0]

    def row(values):
        success = {"mean": sum(values) / len(values), "std": 2.0, "values": values}
        return {"push-v3/pc_success": success, "seeds": len(values), "commits": ["abc1234"],
                "train_s_mean": 100.0}  # fmt: skip

    sweep = {
        "command": "python -m lerobot_primenet.bench.sweep --config=configs/metaworld.json",
        "config": {
            "steps": 5000,
            "batch_size": 64,
            "benchmarks": [{"name": "metaworld_push", "frames": 3000}],
            "methods": [
                {"name": "primenet", "policy_type": "primenet"},
                {"name": "vanilla_bc", "policy_type": "primenet"},
                {"name": "act_equal", "policy_type": "act", "budget": "equal_compute"},
            ],
        },
        "results": {
            "metaworld_push": {
                "primenet": row([80.0, 84.0, 82.0]),
                "vanilla_bc": row([40.0, 44.0, 42.0]),
                "act_equal": row([70.0, 90.0]),
            }
        },
    }
    folder = tmp_path / "metaworld"
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps(sweep))
    demonstrator = {"benchmarks": {"metaworld_push": {"suites": {"push-v3": {"pc_success": 100.0}}}}}
    (folder / "demonstrator.json").write_text(json.dumps(demonstrator))
    text = "\n".join(headline(tmp_path))
    assert "runs at commit(s) abc1234" in text
    line = next(line for line in text.splitlines() if line.startswith("| metaworld_push push-v3 |"))
    cells = [cell.strip() for cell in line.strip("|").split("|")]
    assert cells[1:3] == ["100", "82.0 ± 2.0"]
    assert cells[3].startswith("+40.0 [") and cells[3].endswith("**ahead**")  # against BC
    assert cells[4] == "–"  # key-input-only not run
    assert cells[5].endswith("(2)")  # the stock row has fewer seeds


def test_a_study_file_goes_into_its_sweep_page_one_heading_level_down(tmp_path):
    """A priming study's ``study.md`` becomes a section of the sweep's page: its title dropped, its
    per-column headings under the section's."""
    nested = runpy.run_path(str(REPO / "eval/update_readme.py"))["nested"]
    (tmp_path / "study.md").write_text("# Priming study\n\nThe rule.\n\n## hopper\n\n| a |\n")
    assert nested(tmp_path / "study.md") == ["", "The rule.", "", "### hopper", "", "| a |"]
    assert "## The study's rule applied" in (REPO / "docs/results/priming_study_hopper.md").read_text()


def test_a_generated_block_on_a_docs_page_links_from_that_page(tmp_path):
    relative_links = runpy.run_path(str(REPO / "eval/update_readme.py"))["relative_links"]
    text = "[a](docs/results/bench.md) [b](docs/benchmarks.md#budget-rules) [c](https://x.org/docs/y)"
    # the root page reads them as written
    assert relative_links(text, tmp_path / "README.md", tmp_path) == text
    page = tmp_path / "docs/policies/stock.md"
    assert relative_links(text, page, tmp_path) == (
        "[a](../results/bench.md) [b](../benchmarks.md#budget-rules) [c](https://x.org/docs/y)"
    )
