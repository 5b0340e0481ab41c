"""The "equal_compute" budget: a method trains for as many seconds as a reference method's runs took.

The reference seconds are the mean recorded ``train_s`` of the reference method's finished runs on the
benchmark (over its seeds: one budget per column). They become a step count through the method's own
speed, timed on a short calibration run on the same data just before the run: steps = seconds / (seconds
per step), rounded down to a multiple of the sweep's evaluation points. The reference's seconds include
its start-up and checkpoint writing and the calibration's rate does not, so the method's run takes a
little longer than the reference's; both are recorded beside the result.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

CALIBRATION_STEPS = 200  # steps of the timing run; its first logged step (warm-up) is left out


def reference_train_s(folders: list[Path], bench: str, method: str) -> tuple[float, list[float], Path]:
    """The mean ``train_s`` of ``method``'s finished runs on ``bench`` in the first of ``folders`` (sweep
    results folders) that has any; also the runs' seconds and that folder."""
    for folder in folders:
        runs = sorted((Path(folder) / "runs" / bench / method).glob("seed*/metrics.json"))
        seconds = [float(json.loads(path.read_text())["train_s"]) for path in runs]
        if seconds:
            return float(np.mean(seconds)), seconds, Path(folder)
    raise FileNotFoundError(
        f"No finished run of {method} on {bench} in {[str(f) for f in folders]}: the equal-compute budget "
        "is the reference's training time, so its runs come first."
    )


def seconds_per_step(log_rows: list[dict]) -> float:
    """Training seconds per step from a fast_train log (``step``, ``time_s`` rows), between its first and
    last rows: the first step (graph warm-up, first allocations) is not counted."""
    if len(log_rows) < 2:
        raise ValueError(f"Timing needs at least two logged steps, got {len(log_rows)}.")
    first, last = log_rows[0], log_rows[-1]
    if last["step"] <= first["step"] or last["time_s"] <= first["time_s"]:
        raise ValueError(f"The timing log does not advance: {first} .. {last}.")
    return (last["time_s"] - first["time_s"]) / (last["step"] - first["step"])


def steps_for_seconds(seconds: float, s_per_step: float, multiple: int = 1) -> int:
    """Steps that fit in ``seconds`` at ``s_per_step``, rounded down to a multiple of ``multiple`` (at
    least one multiple)."""
    if seconds <= 0 or s_per_step <= 0:
        raise ValueError(f"Need positive seconds and seconds per step, got {seconds} and {s_per_step}.")
    return max(multiple, int(seconds / s_per_step) // multiple * multiple)
