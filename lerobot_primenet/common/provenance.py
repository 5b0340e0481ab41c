"""Where a committed result came from: the command, the git commit and the date, and the software and
machine that decide a run's numbers."""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

# The distributions whose versions decide a run's numbers (simulator dynamics, kernels, the trainer);
# each is recorded where it is installed.
RECORDED_DISTRIBUTIONS = (
    "torch",
    "numpy",
    "mujoco",
    "gymnasium",
    "lerobot",
    "highway-env",
    "metaworld",
    "stable-baselines3",
    "sbx-rl",
    "jax",
)


def provenance(command: str, argv: list[str] | None = None) -> dict:
    """``command`` plus the script's arguments (``argv``, or the process's own when None), the short
    commit of the working tree and today's date."""
    args = sys.argv[1:] if argv is None else argv
    return {
        "command": " ".join([command, *args]),
        "commit": current_commit(),
        "date": time.strftime("%Y-%m-%d"),
    }


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what :mod:`platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def environment(threads: int | None = None) -> dict:
    """The software versions (:data:`RECORDED_DISTRIBUTIONS` that are installed, and Python) and the machine
    (CPU model, cores this process may use, the thread count the work ran with: ``threads``, else torch's
    intra-op threads here) behind a run's numbers."""
    versions = {"python": platform.python_version()}
    for name in RECORDED_DISTRIBUTIONS:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    if threads is None:
        import torch

        threads = torch.get_num_threads()
    return {
        "versions": versions,
        "cpu": cpu_model(),
        "cores_available": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "threads": threads,
        "platform": platform.platform(),
    }


def load_average() -> list[float] | None:
    """The machine's 1, 5 and 15-minute load averages (None where the OS has none): how much else was
    running beside a timed run."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


# Files the project's scripts generate from run results: a change to them alone does not change the code a
# result came from, so it does not make the tree "dirty" (regenerating a table before committing it would).
GENERATED_PATHS = ("eval/results", "docs/results", "README.md")


def current_commit(cwd: Path | str | None = None) -> str:
    """Short commit of the working tree (``cwd``, or the current folder), ``-dirty`` when tracked files
    other than the generated results (:data:`GENERATED_PATHS`) have uncommitted changes; empty outside git."""
    head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], capture_output=True, text=True, cwd=cwd)
    if head.returncode != 0:
        return ""
    excluded = [f":(top,exclude){path}" for path in GENERATED_PATHS]
    changes = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no", "--", ":(top)", *excluded],
        capture_output=True,
        text=True,
        cwd=cwd,
    ).stdout.strip()
    return head.stdout.strip() + ("-dirty" if changes else "")


def write_result(out: Path, result: dict, table_lines: list[str]) -> None:
    """Write ``results.json`` and ``table.md`` (the lines, as printed) into ``out`` and print the table."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(result, indent=2))
    (out / "table.md").write_text("\n".join(table_lines) + "\n")
    print("\n".join(table_lines))


def write_stamped_result(
    out: Path, command: str, argv: list[str] | None, results: dict, lines: list[str]
) -> str:
    """Close the table with where it came from (command, commit, date), write it and ``results`` (with
    the same stamp) into ``out`` as by :func:`write_result`, and return the table's text."""
    meta = provenance(command, argv)
    lines = [*lines, "", f"`{meta['command']}` at commit {meta['commit']}, {meta['date']}"]
    write_result(out, {**meta, "results": results}, lines)
    return "\n".join(lines)


def write_named_result(out: Path, name: str, meta: dict, payload: dict, lines: list[str]) -> str:
    """Close the table with where it came from (``meta``'s command, commit and date), write it as
    ``<name>.md`` and ``meta`` plus ``payload`` as ``<name>.json`` into ``out``, print it and return its
    text."""
    text = "\n".join(lines) + f"\n\n`{meta['command']}` at commit {meta['commit']}, {meta['date']}\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.md").write_text(text)
    (out / f"{name}.json").write_text(json.dumps({**meta, **payload}, indent=2))
    print(text)
    return text


def write_table_result(script: str, argv: list[str] | None, args, title: str, table) -> str:
    """A benchmark script's table (a DataFrame, rounded to 2 decimals) under ``title``, written by
    :func:`write_named_result` as ``args.name`` into ``args.out`` with the script's arguments and rows."""
    from .tables import markdown_lines

    lines = [title, "", *markdown_lines(table.round(2))]
    payload = {"args": vars(args), "rows": table.to_dict("records")}
    return write_named_result(Path(args.out), args.name, provenance(f"python {script}", argv), payload, lines)
