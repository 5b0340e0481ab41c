"""eval/run_pinned.sh: with CPUS set, the runs it starts (not only the step that lists them) are held to
those cores; without it they may use every core."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    shutil.which("taskset") is None or len(os.sched_getaffinity(0)) < 2,
    reason="needs taskset and at least two usable cores",
)

# Stands in for the interpreter: prints the sweep's `out`, accepts the reference check, and lists one
# "missing run" whose command records the cores it was allowed to run on.
FAKE_PYTHON = """#!/usr/bin/env bash
case "$1" in
  -c) echo results ;;
  -m) echo "$RECORD --benchmark=b --method=m --seed=0" ;;
  *) exit 0 ;;
esac
"""
RECORD = """#!/bin/sh
grep Cpus_allowed_list /proc/self/status | cut -f2 > "$AFFINITY"
"""


def _script(path: Path, text: str) -> Path:
    path.write_text(text)
    path.chmod(0o755)
    return path


def _run_pinned(tmp_path: Path, cpus: str | None) -> str:
    repo = tmp_path / "repo"
    (repo / "eval").mkdir(parents=True)
    (repo / "configs").mkdir()
    shutil.copy(REPO / "eval/run_pinned.sh", repo / "eval/run_pinned.sh")
    (repo / "configs/c.json").write_text('{"out": "results"}')
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "c"], check=True)
    affinity = tmp_path / "affinity"
    env = {
        **os.environ,
        "PYTHON": str(_script(tmp_path / "python", FAKE_PYTHON)),
        "RECORD": str(_script(tmp_path / "record.sh", RECORD)),
        "AFFINITY": str(affinity),
        "PINNED_ROOT": str(tmp_path / "pinned"),
    }
    env.pop("CPUS", None)
    if cpus is not None:
        env["CPUS"] = cpus
    subprocess.run(
        ["bash", "eval/run_pinned.sh", "HEAD", "configs/c.json", ".", "1"], cwd=repo, env=env, check=True
    )
    return affinity.read_text().strip()


def test_cpus_holds_the_runs_to_those_cores(tmp_path):
    core = str(min(os.sched_getaffinity(0)))
    assert _run_pinned(tmp_path, core) == core


def test_without_cpus_the_runs_keep_every_core(tmp_path):
    allowed = _run_pinned(tmp_path, None)
    assert allowed != str(min(os.sched_getaffinity(0)))
