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
