"""Results tables as pandas DataFrames, written as the Markdown every results page uses.

A table is built as a DataFrame whose cells are already formatted (``mean ± std``, ratios); a missing
value (None or NaN) is shown as an en dash. Pages print the DataFrame with :func:`markdown_lines`:
a pipe table with a ``|---|`` rule, no alignment markers, cells as they are.
"""

from __future__ import annotations

import math

import pandas as pd

MISSING = "–"


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return MISSING
    return str(value)


def markdown_lines(frame: pd.DataFrame) -> list[str]:
    """The DataFrame's columns as the header and each row's cells, as Markdown table lines."""
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + "---|" * len(frame.columns)]
    lines += [
        "| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(index=False, name=None)
    ]
    return lines


def mean_pm_std(mean: float, std: float | None, digits: int = 0) -> str:
    """``mean ± std``; a single seed (no std) shows the mean alone."""
    return f"{mean:.{digits}f}" if std is None else f"{mean:.{digits}f} ± {std:.{digits}f}"
