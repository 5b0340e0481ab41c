"""The paper's CARLA NoCrash tables (appendix F, tables 7-9) and a driving sweep's results read beside them.

A driving benchmark trained with the paper's CARLA recipe (L1 loss, reduce-on-plateau schedule: the
``paper_driving`` task piece) gets, in its sweep's ``reproduction.md``, each traffic level's success,
timeout, collision and progress rates next to the paper's, and PrimeNet - vanilla BC on success and on
timeouts with the 95% bootstrap interval over seeds beside the paper's gap. The timeout rate is the
inertia problem's symptom: a car that stopped and never restarted runs out of time.
"""

from __future__ import annotations

import pandas as pd

from ..common.tables import markdown_lines, mean_pm_std
from .config import benchmark_steps
from .stats import difference_ci, verdict

LEVELS = ("empty", "regular", "dense")  # NoCrash-Empty, -Regular, -Dense
# this project's per-level metric keys -> the paper's column titles
METRICS = {
    "pc_success": "success %",
    "pc_timeout": "timeout %",
    "pc_collision": "collision %",
    "progress": "progress %",
}
# Wen et al. (ICML 2022), tables 7-9: {level: {method: (success, progress, collision, timeout)}}, each a
# (mean, std) pair; the paper's DAgger row is "dagger 150k"
_NOCRASH_ROWS = {
    "empty": {
        "vanilla_bc": ((78.4, 11.6), (83.2, 12.0), (1.6, 1.8), (20.0, 12.7)),
        "key_input_only": ((44.9, 6.7), (68.1, 5.3), (39.7, 11.2), (15.4, 5.4)),
        "average_ensemble": ((84.1, 5.0), (88.8, 2.8), (1.0, 0.8), (14.9, 5.3)),
        "primenet": ((89.8, 1.4), (92.6, 0.8), (1.6, 1.3), (8.6, 1.3)),
        "fca": ((70.4, 7.6), (86.1, 6.4), (3.6, 1.8), (26.0, 7.3)),
        "keyframe": ((90.1, 5.7), (92.9, 2.3), (0.6, 0.7), (9.3, 5.4)),
        "history_dropout": ((85.1, 3.7), (93.6, 2.6), (2.2, 1.3), (12.7, 4.2)),
        "dagger": ((83.2, 9.4), (90.4, 6.0), (1.8, 0.9), (15.0, 9.4)),
    },
    "regular": {
        "vanilla_bc": ((67.1, 10.8), (76.5, 10.2), (11.1, 3.1), (21.9, 12.7)),
        "key_input_only": ((37.6, 6.1), (61.2, 4.3), (53.0, 7.9), (10.2, 3.1)),
        "average_ensemble": ((75.8, 3.6), (84.4, 2.0), (12.1, 3.0), (12.4, 4.5)),
        "primenet": ((81.1, 4.0), (88.1, 2.6), (11.9, 3.3), (7.2, 2.8)),
        "fca": ((58.0, 8.0), (78.5, 7.1), (14.7, 3.3), (27.3, 8.8)),
        "keyframe": ((74.4, 7.3), (83.2, 3.4), (13.8, 2.7), (11.9, 5.8)),
        "history_dropout": ((70.1, 4.0), (82.1, 2.2), (18.3, 5.2), (12.2, 4.4)),
        "dagger": ((69.7, 8.4), (80.6, 6.0), (14.8, 2.9), (15.9, 8.5)),
    },
    "dense": {
        "vanilla_bc": ((34.1, 7.5), (62.2, 9.4), (30.2, 7.9), (36.1, 14.5)),
        "key_input_only": ((13.1, 1.8), (40.8, 3.0), (76.4, 3.5), (11.1, 2.9)),
        "average_ensemble": ((41.7, 3.1), (71.5, 3.2), (43.7, 4.0), (15.0, 0.8)),
        "primenet": ((49.3, 3.6), (75.0, 1.6), (39.4, 5.0), (12.0, 1.9)),
        "fca": ((31.2, 5.2), (66.5, 4.1), (34.4, 8.1), (35.3, 9.6)),
        "keyframe": ((41.9, 6.2), (70.2, 4.0), (33.9, 6.6), (24.8, 7.9)),
        "history_dropout": ((35.6, 3.5), (67.0, 2.7), (45.3, 3.5), (20.3, 5.6)),
        "dagger": ((42.7, 5.7), (71.3, 1.9), (35.0, 3.6), (23.0, 7.1)),
    },
}
_PAPER_ORDER = ("pc_success", "progress", "pc_collision", "pc_timeout")
# {level: {method: {metric key: (mean, std)}}}
NOCRASH = {
    level: {method: dict(zip(_PAPER_ORDER, cells, strict=True)) for method, cells in rows.items()}
    for level, rows in _NOCRASH_ROWS.items()
}
# the paper's CARLA recipe as a benchmark's policy flags (configs/tasks/paper_driving.json)
PAPER_RECIPE = {"loss": "l1", "lr_schedule": "plateau_decay"}
SUMMARY_COLUMNS = [
    "traffic",
    "BC timeout % here (paper)",
    "PrimeNet - BC timeout [95% CI]",
    "the paper's timeout gap",
    "PrimeNet - BC success [95% CI]",
    "the paper's success gap",
]


def paper_benchmarks(sweep: dict) -> list[str]:
    """The driving benchmarks of a sweep trained with the paper's CARLA recipe and scored on all three
    NoCrash traffic levels (a sweep with another loss or schedule is not set beside the paper)."""
    names = []
    for bench in sweep.get("config", {}).get("benchmarks", []):
        overrides = bench.get("policy_overrides", {})
        recipe = all(overrides.get(key) == value for key, value in PAPER_RECIPE.items())
        levels = not bench.get("suites") or set(LEVELS) <= set(bench["suites"])
        rows = sweep["results"].get(bench["name"], {})
        own = any(method in rows for method in NOCRASH[LEVELS[0]])  # not only another sweep's rows
        if bench.get("env") == "urban_driving" and recipe and levels and own:
            names.append(bench["name"])
    return names


def _budget(config: dict, bench: dict) -> str:
    steps = benchmark_steps(config["steps"], config["batch_size"], bench["frames"], bench.get("epochs"))
    epochs = "" if bench.get("epochs") is None else f"{bench['epochs']} epochs = "
    return f"{epochs}{steps} steps at batch {config['batch_size']}"


def _here(entry: dict | None, key: str) -> str:
    if entry is None or key not in entry:
        return "–"
    return mean_pm_std(entry[key]["mean"], entry[key]["std"], 1)


def level_table(rows: dict, level: str) -> list[str]:
    """One traffic level: a row per paper method, each metric as "here (paper's)"."""
    table = []
    for method, paper_cells in NOCRASH[level].items():
        entry = rows.get(method)
        seeds = "–" if entry is None else entry["seeds"]
        cells = {
            title: f"{_here(entry, f'{level}/{key}')} ({mean_pm_std(*paper_cells[key], 1)})"
            for key, title in METRICS.items()
        }
        table.append({"method": method, **cells, "seeds here": seeds})
    return markdown_lines(pd.DataFrame(table, columns=["method", *METRICS.values(), "seeds here"]))


def _gap(pn: dict, bc: dict, key: str, fewer_is_better: bool) -> str:
    gap = pn[key]["mean"] - bc[key]["mean"]
    ci = difference_ci(pn[key]["values"], bc[key]["values"])
    word = verdict(ci)
    if fewer_is_better:
        word = {"ahead": "more", "below": "fewer"}.get(word, word)
    word = word if word in ("inside", "n/a") else f"**{word}**"
    interval = "" if ci is None else f" [{ci[0]:+.1f}, {ci[1]:+.1f}]"
    return f"{gap:+.1f}{interval} {word}"


def summary_table(rows: dict) -> list[str]:
    """Per level: vanilla BC's timeouts beside the paper's, and PrimeNet - BC on timeouts and success."""
    pn, bc = rows.get("primenet"), rows.get("vanilla_bc")
    table = []
    for level in LEVELS:
        paper_pn, paper_bc = NOCRASH[level]["primenet"], NOCRASH[level]["vanilla_bc"]
        row = {
            "traffic": level,
            "BC timeout % here (paper)": f"{_here(bc, f'{level}/pc_timeout')} ({paper_bc['pc_timeout'][0]:.1f})",
            "the paper's timeout gap": f"{paper_pn['pc_timeout'][0] - paper_bc['pc_timeout'][0]:+.1f}",
            "the paper's success gap": f"{paper_pn['pc_success'][0] - paper_bc['pc_success'][0]:+.1f}",
        }
        if pn is not None and bc is not None and f"{level}/pc_timeout" in pn and f"{level}/pc_timeout" in bc:
            row["PrimeNet - BC timeout [95% CI]"] = _gap(pn, bc, f"{level}/pc_timeout", fewer_is_better=True)
            row["PrimeNet - BC success [95% CI]"] = _gap(pn, bc, f"{level}/pc_success", fewer_is_better=False)
        table.append(row)
    return markdown_lines(pd.DataFrame(table, columns=SUMMARY_COLUMNS))


def render(folder_name: str, sweep: dict) -> str | None:
    """The NoCrash side-by-side pages of a sweep's paper-recipe driving benchmarks, or None if it has none."""
    benches = paper_benchmarks(sweep)
    if not benches:
        return None
    config = {b["name"]: b for b in sweep["config"]["benchmarks"]}
    lines = []
    for bench in benches:
        rows = sweep["results"][bench]
        lines += [
            f"### `{folder_name}` `{bench}` beside the paper's CARLA NoCrash tables",
            "",
            f"The paper's recipe capped at {_budget(sweep['config'], config[bench])}. Rates in % of routes, "
            "mean ± std over seeds (ddof=1) here, the paper's (its tables 7-9, CARLA) in parentheses; the "
            "paper's DAgger row is its 150k-query DAgger. Off-road routes have no column in the paper.",
            "",
            "PrimeNet - vanilla BC with its 95% bootstrap interval over seeds: **fewer** / **more** timeouts "
            "and **ahead** / **below** on success only where the interval excludes 0; the paper's gap beside it.",
            "",
            *summary_table(rows),
            "",
        ]
        for level in LEVELS:
            lines += [
                f"#### {level} traffic (NoCrash-{level.capitalize()})",
                "",
                *level_table(rows, level),
                "",
            ]
    lines += [f"From `{sweep['command']}` at commit {sweep['commit']}, {sweep['date']}."]
    return "\n".join(lines) + "\n"
