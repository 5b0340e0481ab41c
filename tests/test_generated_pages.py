"""The generated pages are what the committed result files give: README.md and docs/ (update_readme), the
experts table (the shipped cards) and every sweep's verdict. The scripts run as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "command",
    [
        ["eval/update_readme.py", "--check=true"],
        ["eval/experts_table.py", "--check=true"],
        ["-m", "lerobot_primenet.bench.verdict", "--all=true", "--check=true"],
    ],
    ids=["readme_and_docs", "experts_table", "verdicts"],
)
def test_generated_pages_match_the_committed_results(command):
    done = subprocess.run([sys.executable, *command], cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f"stale pages; rerun without --check=true:\n{done.stdout}{done.stderr}"


def test_every_sweep_has_its_results_page():
    from lerobot_primenet.bench.verdict import is_sweep

    results = {
        p.parent.name
        for p in (REPO / "eval/results").glob("*/results.json")
        if is_sweep(json.loads(p.read_text()))
    }
    pages = {p.stem for p in (REPO / "docs/results").glob("*.md")}
    assert not results - pages, f"sweeps without a page in docs/results/: {sorted(results - pages)}"
