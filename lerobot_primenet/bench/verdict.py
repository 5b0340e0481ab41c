"""Where PrimeNet wins, where it does not, and by how much: a sweep's table read against its PrimeNet row.

    primenet-verdict --folders='[eval/results/bench, eval/results/bench_driving]'
    primenet-verdict --all=true                  # every results folder with a PrimeNet row
    primenet-verdict --all=true --check=true     # (python -m lerobot_primenet.bench.verdict: the same)

For each results folder written by ``python -m lerobot_primenet.bench.sweep`` this reads its
``results.json`` and writes ``verdict.md`` beside it: for every other row and every column (a MuJoCo
benchmark's return; a driving traffic level's success %), the gap = PrimeNet's mean minus the row's mean
with its 95% bootstrap interval over seeds (:mod:`lerobot_primenet.bench.stats`), and "ahead" / "below"
only where that interval excludes 0. The verdict is a pure function of ``results.json`` (it cites that
file's command, commit and date, not its own), so prose about wins and losses reads off a generated file,
and ``--check`` fails when a verdict is stale. A sweep of the paper's table-2 columns at its budget also
gets ``reproduction.md`` (:mod:`lerobot_primenet.bench.paper`), and so does a driving sweep trained with the
paper's CARLA recipe (:mod:`lerobot_primenet.bench.paper_nocrash`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd

from ..common.tables import markdown_lines
from . import paper, paper_nocrash
from .config import benchmark_steps, row_name
from .stats import CONFIDENCE, difference_ci, verdict
from .training_log import diverged_note

RESULTS = Path("eval") / "results"
REFERENCE = "primenet"
SUCCESS_SUFFIX = "/pc_success"
# gradient steps of LeRobot's published training runs of its stock policies (ACT on ALOHA sim transfer
# cube, Diffusion and VQ-BeT on PushT), the yardstick for "under-trained"
PUBLISHED_STEPS = {"act": 100_000, "diffusion": 200_000, "vqbet": 250_000}
FRAMINGS = {
    "steps": "equal gradient steps with the plugin's methods",
    "equal_compute": "equal training time with the reference method's runs",
    "converged": "trained until its held-out loss stopped improving or it reached its step cap",
}


@dataclass(frozen=True)
class StockRow:
    """A stock LeRobot row of a sweep: its budget rule and the gradient steps its runs trained."""

    name: str
    policy_type: str
    budget: str  # a key of FRAMINGS
    steps: list[int]  # planned steps per benchmark ("steps"), else each finished run's
    cap: int | None = None  # a converged row's max_steps

    @property
    def framing(self) -> str:
        return FRAMINGS[self.budget]

    @property
    def published_steps(self) -> int:
        return PUBLISHED_STEPS[self.policy_type]

    @property
    def under_trained(self) -> bool:
        return bool(self.steps) and max(self.steps) < self.published_steps

    def steps_text(self) -> str:
        """``"900"`` or ``"40000-100000"``; empty before any run finished."""
        if not self.steps:
            return ""
        low, high = min(self.steps), max(self.steps)
        return f"{low}" + (f"-{high}" if high > low else "")


def stock_rows(config: dict, results: dict | None = None) -> list[StockRow]:
    """The stock LeRobot rows of a sweep (policy types with a published budget), in config order; steps
    of a time budget or a stopping rule come from ``results``."""
    stock = [m for m in config.get("methods", []) if m["policy_type"] in PUBLISHED_STEPS]
    if not stock:
        return []
    planned = [
        benchmark_steps(config["steps"], config["batch_size"], b["frames"], b.get("epochs"))
        for b in config["benchmarks"]
    ]
    rows = []
    for method in stock:
        budget = method.get("budget", "steps")
        steps = planned if budget == "steps" else _steps_trained(results or {}, method["name"])
        cap = (method.get("early_stopping") or {}).get("max_steps") if budget == "converged" else None
        rows.append(StockRow(method["name"], method["policy_type"], budget, steps, cap))
    return rows


def stock_notes(config: dict, results: dict | None = None) -> list[str]:
    """One line per stock LeRobot row of a sweep: which comparison it is (its budget rule), the steps it
    trained where a time budget or a stopping rule set them (from ``results``), and whether that is fewer
    than LeRobot's published run of that policy."""
    rows = stock_rows(config, results)
    if not rows:
        return []
    notes = []
    for row in rows:
        line = f"{row.name} ({row.policy_type}): {row.framing}"
        if row.budget != "steps" and row.steps:
            line += f", {row.steps_text()} steps"
            if row.cap is not None:
                line += f" (cap {row.cap}; {sum(s >= row.cap for s in row.steps)} of {len(row.steps)} runs reached it)"
        if row.under_trained:
            if row.budget == "steps":
                line += f", at most {max(row.steps)} steps"
            line += (
                f": under-trained relative to LeRobot's published budget for {row.policy_type} "
                f"({row.published_steps} steps)"
            )
        notes.append(line + ".")
    return [
        *notes,
        "Where a stock row's settings differ from its LeRobot preset, the sweep config's `deviations` say why.",
    ]


def _steps_trained(results: dict, method: str) -> list[int]:
    """Every run's trained steps of one method over the benchmarks of a sweep's results."""
    return [s for rows in results.values() for s in rows.get(method, {}).get("steps_trained", [])]


def reference_row(rows: dict) -> str | None:
    """The PrimeNet row of one benchmark: this sweep's own ``primenet``, else one taken from its
    ``compare_with`` sweep (``primenet (<folder>)``)."""
    return row_name(rows, REFERENCE)


def columns(bench: str, entry: dict) -> list[tuple[str, str]]:
    """``[(column title, metric key)]`` of one benchmark: its return, or each traffic level's success."""
    levels = [key[: -len(SUCCESS_SUFFIX)] for key in entry if key.endswith(SUCCESS_SUFFIX)]
    if levels:
        return [(f"{bench} {level} (success %)", f"{level}{SUCCESS_SUFFIX}") for level in levels]
    return [(f"{bench} (return)", "return")]


def seed_values(entry: dict, key: str) -> tuple[float, float | None, list[float]]:
    """(mean, std, per-seed values) of one metric of one row."""
    if key == "return":
        return entry["return_mean"], entry["return_std"], entry["returns"]
    return entry[key]["mean"], entry[key]["std"], entry[key]["values"]


def compare(results: dict) -> list[dict]:
    """One record per (column, other row): both means and stds, their seeds, the gap and the verdict."""
    records = []
    for bench, rows in results.items():
        ref = reference_row(rows)
        if ref is None:
            continue
        for title, key in columns(bench, rows[ref]):
            p_mean, p_std, p_values = seed_values(rows[ref], key)
            for name, entry in rows.items():
                if name == ref:
                    continue
                m_mean, m_std, m_values = seed_values(entry, key)
                gap = p_mean - m_mean
                ci = difference_ci(p_values, m_values)
                records.append(
                    {
                        "column": title,
                        "method": name,
                        "reference": ref,
                        "primenet_mean": p_mean,
                        "primenet_std": p_std,
                        "primenet_seeds": rows[ref]["seeds"],
                        "method_mean": m_mean,
                        "method_std": m_std,
                        "method_seeds": entry["seeds"],
                        "gap": gap,
                        "ci": ci,
                        "verdict": verdict(ci),
                    }
                )
    return records


def stock_comparisons(sweep: dict) -> list[dict]:
    """Per stock row with finished runs: its :class:`StockRow`, PrimeNet's verdicts against it over the
    sweep's columns (``compare`` records) and the mean training seconds of both (over benchmarks)."""
    records = compare(sweep["results"])
    out = []
    for row in stock_rows(sweep["config"], sweep["results"]):
        mine = [r for r in records if r["method"] == row.name]
        if not mine:
            continue
        benches = [rows for rows in sweep["results"].values() if row.name in rows]
        train = [rows[row.name]["train_s_mean"] for rows in benches]
        ref_train = [rows[ref]["train_s_mean"] for rows in benches if (ref := reference_row(rows))]
        out.append(
            {
                "row": row,
                "records": mine,
                "train_s": sum(train) / len(train),
                "reference_train_s": sum(ref_train) / len(ref_train) if ref_train else None,
                "parameters": benches[0][row.name].get("parameters"),
            }
        )
    return out


def _number(value: float, percent: bool) -> str:
    return f"{value:.1f}" if percent else f"{value:.0f}"


def _signed(value: float, percent: bool) -> str:
    return ("+" if value >= 0 else "−") + _number(abs(value), percent)


def gap_text(record: dict) -> str:
    """One ``compare`` record as a cell: ``+885 [+385, +1271] **ahead**``, with the row's seed count in
    parentheses where it has fewer seeds than PrimeNet."""
    percent = "success" in record["column"]
    gap = _signed(record["gap"], percent)
    if record["ci"] is not None:
        gap += f" [{_signed(record['ci'][0], percent)}, {_signed(record['ci'][1], percent)}]"
    word = f"**{record['verdict']}**" if record["verdict"] in ("ahead", "below") else record["verdict"]
    seeds = f" ({record['method_seeds']})" if record["method_seeds"] < record["primenet_seeds"] else ""
    return f"{gap} {word}{seeds}"


def render(folder_name: str, sweep: dict) -> str | None:
    """The verdict table of one sweep (a row per other method, a column per benchmark or traffic level),
    or None when no benchmark of it has a PrimeNet row."""
    records = compare(sweep["results"])
    if not records:
        return None
    titles = list(dict.fromkeys(r["column"] for r in records))
    methods = list(dict.fromkeys(r["method"] for r in records))
    by_cell = {(r["method"], r["column"]): r for r in records}
    refs = {r["column"]: r for r in records}  # any record of a column carries PrimeNet's numbers
    lines = [
        f"PrimeNet against every other row of `{folder_name}`: gap = PrimeNet's mean minus the row's, "
        f"[{CONFIDENCE:.0%} bootstrap interval over seeds]; **ahead** / **below** only where the interval "
        "excludes 0, else inside; n/a where a row has fewer than two seeds; mean ± std with ddof=1; "
        "in parentheses a row's seed count where it has fewer seeds than PrimeNet",
        "",
    ]
    tally = "ahead / inside / below"
    ref = refs[titles[0]]["reference"]
    prime = {"method": "PrimeNet" if ref == REFERENCE else f"PrimeNet{ref[len(REFERENCE) :]}"}
    for title in titles:
        r, percent = refs[title], "success" in title
        std = "" if r["primenet_std"] is None else f" ± {_number(r['primenet_std'], percent)}"
        prime[title] = f"{_number(r['primenet_mean'], percent)}{std}"
    rows = [{**prime, tally: ""}]
    for method in methods:
        row, counts = {"method": method}, {"ahead": 0, "inside": 0, "below": 0, "n/a": 0}
        for title in titles:
            r = by_cell.get((method, title))
            if r is None:
                continue
            counts[r["verdict"]] += 1
            row[title] = gap_text(r)
        rows.append({**row, tally: f"{counts['ahead']} / {counts['inside']} / {counts['below']}"})
    lines += markdown_lines(pd.DataFrame(rows, columns=["method", *titles, tally]))
    notes = stock_notes(sweep["config"], sweep["results"])
    lines += ["", "Stock LeRobot rows:", "", *(f"- {note}" for note in notes)] if notes else []
    lines += ["", *diverged] if (diverged := diverged_note(sweep["results"])) else []
    lines += ["", f"From `{sweep['command']}` at commit {sweep['commit']}, {sweep['date']}."]
    return "\n".join(lines) + "\n"


def is_sweep(data: dict) -> bool:
    """A results.json written by the sweep (its config lists methods), not another script's."""
    return "methods" in data.get("config", {})


def folders_with_primenet(root: Path = RESULTS) -> list[Path]:
    """Every sweep folder under ``root`` with a PrimeNet row on some benchmark."""
    return sorted(
        p.parent
        for p in root.glob("*/results.json")
        if is_sweep(data := json.loads(p.read_text())) and compare(data["results"])
    )


@dataclass
class VerdictArgs:
    """Which sweeps to judge, and whether only to check their pages."""

    folders: list[str] = field(default_factory=list)  # results folders (each with results.json)
    all: bool = False  # every folder under eval/results with a PrimeNet row
    check: bool = False  # only report stale or missing verdict.md / reproduction.md files


def main(argv: list[str] | None = None) -> int:
    args = draccus.parse(VerdictArgs, args=argv)
    folders = [*map(Path, args.folders), *(folders_with_primenet() if args.all else [])]
    if not folders:
        raise ValueError(
            "Name at least one results folder (--folders='[eval/results/x]'), or pass --all=true."
        )
    stale = []
    for folder in folders:
        path = folder / "results.json"
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist: tabulate the sweep first (--table_only=true).")
        sweep = json.loads(path.read_text())
        text = render(folder.name, sweep)
        if text is None:
            raise ValueError(f"{path} has no PrimeNet row (`{REFERENCE}` or `{REFERENCE} (<folder>)`).")
        pages = {folder / "verdict.md": text}
        beside_paper = [
            page
            for page in (paper.render(folder.name, sweep), paper_nocrash.render(folder.name, sweep))
            if page
        ]
        reproduction = folder / "reproduction.md"
        if beside_paper:
            pages[reproduction] = "\n".join(beside_paper)
        elif reproduction.exists():  # the sweep is no longer set beside the paper
            if args.check:
                stale.append(f"{reproduction} (should not exist)")
            else:
                reproduction.unlink()
        for target, page in pages.items():
            if args.check:
                if not target.exists() or target.read_text() != page:
                    stale.append(str(target))
                continue
            target.write_text(page)
            print(page)
    if stale:
        print(
            "stale or missing (run python -m lerobot_primenet.bench.verdict --all=true): " + ", ".join(stale)
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
