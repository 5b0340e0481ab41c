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
