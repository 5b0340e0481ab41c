"""What a run's committed ``run.log`` says about its training: the loss it ended at, and whether that
marks a run whose training diverged.

``fast_train`` prints its summary (a dict with ``final_loss``) as the last line of a training command, and
the sweep keeps that output in each run's ``run.log`` (committed; the checkpoints and their CSV logs are
not). A resumed run prints one summary per command: the last is the run's end. DAgger prints its own log,
so a DAgger run has no final loss here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from .config import row_name

SUMMARY_START = "{'steps':"
# A row's mean final training loss this many times vanilla BC's on the same benchmark marks a run whose
# training diverged: the plugin's methods share BC's loss on the action, so a working run ends near BC's
# (the sweep keeps no final loss for a stock policy, whose loss is its own objective).
DIVERGENCE_FACTOR = 100.0
BASELINE = "vanilla_bc"


def final_training_loss(run_log: Path) -> float | None:
    """The ``final_loss`` of the last ``fast_train`` summary in ``run_log``, or None without one."""
    if not run_log.exists():
        return None
    loss = None
    for line in run_log.read_text(errors="replace").splitlines():
        if line.startswith(SUMMARY_START):
            try:
                summary = ast.literal_eval(line)
            except (ValueError, SyntaxError):
                continue  # a line cut short (a run killed while printing)
            if isinstance(summary, dict) and summary.get("final_loss") is not None:
                loss = float(summary["final_loss"])
    return loss


def diverged_rows(table: dict, factor: float = DIVERGENCE_FACTOR) -> list[dict]:
    """``{"benchmark", "method", "final_loss", "baseline_loss"}`` for every row of ``table`` (benchmark ->
    method -> entry with ``final_losses``) whose mean final loss is not finite or is ``factor`` times
    vanilla BC's on its benchmark (its own row, or the one from its ``compare_with``) or more."""
    found = []
    for bench, rows in table.items():
        baseline_row = row_name(rows, BASELINE)  # a stock sweep's BC row comes from its compare_with
        baseline = None if baseline_row is None else _mean_loss(rows[baseline_row])
        for method, entry in rows.items():
            loss = _mean_loss(entry)
            if method == baseline_row or loss is None:
                continue
            if not np.isfinite(loss) or (baseline is not None and loss >= factor * baseline):
                found.append(
                    {"benchmark": bench, "method": method, "final_loss": loss, "baseline_loss": baseline}
                )
    return found


def diverged_note(table: dict) -> list[str]:
    """One line naming the rows whose training diverged (none: no line)."""
    rows = diverged_rows(table)
    if not rows:
        return []
    cells = [
        f"{r['method']} on {r['benchmark']} (final training loss {r['final_loss']:.4g}"
        + ("" if r["baseline_loss"] is None else f" against {BASELINE}'s {r['baseline_loss']:.4g}")
        + ")"
        for r in rows
    ]
    return [
        f"Training diverged (mean final training loss {DIVERGENCE_FACTOR:g} times {BASELINE}'s or more, or not "
        f"finite; each run's `run.log`): {'; '.join(cells)}. Those rows measure a failed training, not the "
        "method at its best."
    ]


def _mean_loss(entry: dict) -> float | None:
    losses = [loss for loss in entry.get("final_losses", []) if loss is not None]
    return float(np.mean(losses)) if losses else None
