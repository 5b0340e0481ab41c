"""The paper's table 2 (MuJoCo rewards, mean ± std over 3 seeds) and a sweep's results read beside it.

``reproduction.md`` of a sweep whose benchmarks are the paper's columns puts each method's return next to
the paper's, and PrimeNet / vanilla BC as a ratio with PrimeNet - BC and its 95% bootstrap interval.
"""

from __future__ import annotations

import pandas as pd

from ..common.tables import markdown_lines
from .stats import difference_ci, verdict

# Wen et al. (ICML 2022), table 2: {method: {column: (mean, std)}}
TABLE2 = {
    "vanilla_bc": {"hopper": (628, 99), "ant": (2922, 1266), "halfcheetah": (639, 121)},
    "key_input_only": {"hopper": (589, 94), "ant": (4198, 433), "halfcheetah": (489, 77)},
    "average_ensemble": {"hopper": (504, 47), "ant": (4659, 396), "halfcheetah": (729, 50)},
    "primenet": {"hopper": (1124, 135), "ant": (4798, 304), "halfcheetah": (1448, 74)},
    "fca": {"hopper": (831, 108), "ant": (3727, 926), "halfcheetah": (1148, 81)},
    "keyframe": {"hopper": (696, 28), "ant": (2930, 1321), "halfcheetah": (1062, 127)},
    "history_dropout": {"hopper": (539, 33), "ant": (4069, 517), "halfcheetah": (1215, 70)},
    "dagger": {"hopper": (2383, 294), "ant": (4097, 418), "halfcheetah": (1842, 10)},
}
# this project's benchmark name -> the paper's column (its setting: noisy joint velocities)
COLUMNS = {
    "hopper_noisy_velocity": "hopper",
    "halfcheetah_noisy_velocity": "halfcheetah",
    "ant_noisy_velocity": "ant",
}


PAPER_EPOCHS = 1000


def paper_columns(sweep: dict) -> list[str]:
    """The benchmarks of a sweep that are columns of the paper's table 2 run at its budget (1000 epochs)
    with rows of the paper's methods of its own: a shorter sweep on the same tasks, or one of other
    policies shown beside another sweep's rows, is not set beside the paper."""
    benchmarks = sweep.get("config", {}).get("benchmarks", [])
    at_protocol = {b["name"] for b in benchmarks if b.get("epochs") == PAPER_EPOCHS}
    return [
        bench
        for bench, rows in sweep["results"].items()
        if bench in COLUMNS and bench in at_protocol and any(method in rows for method in TABLE2)
    ]


def protocol_columns(sweep: dict) -> list[str]:
    """The benchmarks of a sweep run at the paper's budget (1000 epochs) with PrimeNet and vanilla BC
    rows, whether or not table 2 has them as a column (Walker2d: the paper's appendix G names it)."""
    benchmarks = sweep.get("config", {}).get("benchmarks", [])
    at_protocol = {b["name"] for b in benchmarks if b.get("epochs") == PAPER_EPOCHS}
    return [
        bench
        for bench, rows in sweep["results"].items()
        if bench in at_protocol and "primenet" in rows and "vanilla_bc" in rows
    ]


def _cell(entry: dict | None) -> str:
    if entry is None:
        return "–"
    std = entry.get("return_std")
    return f"{entry['return_mean']:.0f}" + ("" if std is None else f" ± {std:.0f}")


SUMMARY_COLUMNS = ["benchmark", "PrimeNet / BC here", "in the paper", "PrimeNet - BC [95% CI]", "verdict"]


def render(folder_name: str, sweep: dict) -> str | None:
    """The side-by-side table and the PrimeNet / BC summary, or None if no benchmark is a paper column."""
    results = sweep["results"]
    benches = paper_columns(sweep)
    if not benches:
        return None
    lines = [
        f"`{folder_name}` beside the paper's table 2 (returns, mean ± std over seeds, ddof=1 here; "
        "the paper's in parentheses)",
        "",
    ]
    side_by_side = [
        {
            "method": method,
            **{
                bench: f"{_cell(results[bench].get(method))} ({paper[COLUMNS[bench]][0]} ± {paper[COLUMNS[bench]][1]})"
                for bench in benches
            },
        }
        for method, paper in TABLE2.items()
    ]
    lines += markdown_lines(pd.DataFrame(side_by_side, columns=["method", *benches]))
    lines += [
        "",
        "PrimeNet against vanilla BC: the ratio of their means, the gap PrimeNet - BC and its 95% bootstrap "
        "interval over seeds; **ahead** / **below** only where the interval excludes 0.",
        "",
    ]
    lines += summary_table(results, benches)
    lines += ["", f"From `{sweep['command']}` at commit {sweep['commit']}, {sweep['date']}."]
    return "\n".join(lines) + "\n"


def summary_table(results: dict, benches: list[str]) -> list[str]:
    """Per paper column: PrimeNet / vanilla BC here and in the paper, PrimeNet - BC with its 95% interval
    and the verdict it gives."""
    summary = []
    for bench in benches:
        row = {"benchmark": bench, "in the paper": "– (no column)"}
        if bench in COLUMNS:
            paper_bc, paper_pn = (
                TABLE2["vanilla_bc"][COLUMNS[bench]][0],
                TABLE2["primenet"][COLUMNS[bench]][0],
            )
            row["in the paper"] = f"{paper_pn / paper_bc:.2f}"
        pn, bc = results[bench].get("primenet"), results[bench].get("vanilla_bc")
        if pn is None or bc is None:
            summary.append({**row, "verdict": "not run yet"})
            continue
        ci = difference_ci(pn["returns"], bc["returns"])
        gap = pn["return_mean"] - bc["return_mean"]
        interval = "" if ci is None else f" [{ci[0]:+.0f}, {ci[1]:+.0f}]"
        word = verdict(ci)
        word = f"**{word}**" if word in ("ahead", "below") else word
        summary.append(
            {
                **row,
                "PrimeNet / BC here": f"{pn['return_mean'] / bc['return_mean']:.2f}",
                "PrimeNet - BC [95% CI]": f"{gap:+.0f}{interval}",
                "verdict": f"{word} ({pn['seeds']} vs {bc['seeds']} seeds)",
            }
        )
    return markdown_lines(pd.DataFrame(summary, columns=SUMMARY_COLUMNS))
