"""The priming study's decision rule (``docs/priming_study.md``), applied to a study sweep's results.

    python -m lerobot_primenet.bench.priming_study --results=eval/results/priming_study_hopper

Per benchmark of the sweep's ``results.json``: whether the copycat gap exists there (key-input-only
ahead of vanilla BC), and for every PrimeNet-family row whether it beats both baselines (the 95% bootstrap
interval of each difference above 0), how it stands against its own priming module acting alone (its
``, g alone`` row) and whether f follows its prime (the do(zeta) effect at the last checkpoint). Writes
``study.md`` beside ``results.json``; the rule's thresholds are the constants below, fixed before the runs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd

from ..common.tables import markdown_lines, mean_pm_std
from .report import priming_row
from .stats import difference_ci, verdict

BC, KEY_INPUT_ONLY = "vanilla_bc", "key_input_only"
# do(zeta) effect at the last checkpoint: f "follows" its prime at or above FOLLOWS (half of a one-for-one
# pass-through), "ignores" it below IGNORES, "partly" in between
FOLLOWS, IGNORES = 0.5, 0.2


def comparison(rows: dict, name: str, other: str) -> dict | None:
    """Mean of ``name`` minus mean of ``other`` (the headline per seed: a return, or driving's success
    averaged over traffic levels), its 95% interval and verdict; None where either row is missing."""
    if name not in rows or other not in rows:
        return None
    ours, theirs = rows[name]["returns"], rows[other]["returns"]
    ci = difference_ci(ours, theirs)
    return {"gap": float(np.mean(ours) - np.mean(theirs)), "ci": ci, "verdict": verdict(ci)}


def final_dozeta(entry: dict) -> list[float]:
    """Each seed's do(zeta) effect at its last checkpoint (its mechanism curve's last point)."""
    finals = []
    for curve in entry.get("mechanism_curves", {}).values():
        points = [p for p in curve if "dozeta_effect" in p]
        if points:
            finals.append(max(points, key=lambda p: p["step"])["dozeta_effect"])
    return finals


def follows(effects: list[float]) -> str:
    if not effects:
        return "n/a"
    mean = float(np.mean(effects))
    return "follows" if mean >= FOLLOWS else "ignores" if mean < IGNORES else "partly"


def judge(rows: dict, variants: list[str]) -> dict:
    """The rule on one benchmark: the copycat gap, then every variant against both baselines, its g alone
    and its prime."""
    gap = comparison(rows, KEY_INPUT_ONLY, BC)
    judged = []
    for name in variants:
        if name not in rows:
            continue
        versus = {base: comparison(rows, name, base) for base in (BC, KEY_INPUT_ONLY)}
        effects = final_dozeta(rows[name])
        judged.append(
            {
                "variant": name,
                "seeds": rows[name]["seeds"],
                "mean": rows[name]["return_mean"],
                "std": rows[name]["return_std"],
                "versus": versus,
                "versus_g_alone": comparison(rows, name, priming_row(name)),
                "dozeta_effect": float(np.mean(effects)) if effects else None,
                "follows_prime": follows(effects),
                "beats_both": all(v is not None and v["verdict"] == "ahead" for v in versus.values()),
            }
        )
    winners = [v["variant"] for v in judged if v["beats_both"]]
    gap_exists = gap is not None and gap["verdict"] == "ahead"
    if gap is None:
        answer = "not decided: a baseline row is missing"
    elif gap["verdict"] == "n/a":
        answer = "not decided yet: a baseline has fewer than 2 finished seeds"
    elif not gap_exists:
        answer = "not asked here: key-input-only is not ahead of vanilla BC (no copycat gap to close)"
    elif winners:
        answer = "yes: " + ", ".join(winners) + " beat(s) both baselines"
    else:
        answer = "no: no PrimeNet form beats both baselines"
    return {"copycat_gap": gap, "variants": judged, "answer": answer}


def _gap_cell(record: dict | None) -> str | None:
    if record is None:
        return None
    text = f"{record['gap']:+.1f}"
    if record["ci"] is not None:
        text += f" [{record['ci'][0]:+.1f}, {record['ci'][1]:+.1f}]"
    return f"{text} {record['verdict']}"


def render(results: dict, variants: list[str], source: str) -> str:
    lines = [
        "# Priming study: the decision rule applied",
        "",
        "The rule (fixed before the runs) is in `docs/priming_study.md`: a variant *beats both* where the 95%",
        "bootstrap interval of its difference to vanilla BC and to key-input-only are both above 0; f",
        f"*follows* its prime at a final do(zeta) effect >= {FOLLOWS}, *ignores* it below {IGNORES}.",
    ]
    for bench, rows in results.items():
        decided = judge(rows, variants)
        table = [
            {
                "variant": v["variant"],
                "seeds": v["seeds"],
                "score": mean_pm_std(v["mean"], v["std"]),
                "− vanilla BC": _gap_cell(v["versus"][BC]),
                "− key-input-only": _gap_cell(v["versus"][KEY_INPUT_ONLY]),
                "− its g alone": _gap_cell(v["versus_g_alone"]),
                "do(zeta) effect": None if v["dozeta_effect"] is None else f"{v['dozeta_effect']:.2f}",
                "f and its prime": v["follows_prime"],
                "beats both": "**yes**" if v["beats_both"] else "no",
            }
            for v in decided["variants"]
        ]
        lines += [
            "",
            f"## {bench}",
            "",
            f"Copycat gap (key-input-only − vanilla BC): {_gap_cell(decided['copycat_gap'])}.",
            "",
            *(
                markdown_lines(pd.DataFrame(table)) + [""]
                if table
                else ["No PrimeNet-family run has finished yet.", ""]
            ),
            f"**Answer: {decided['answer']}.**",
        ]
    return "\n".join([*lines, "", source]) + "\n"


def primenet_family(config: dict) -> list[str]:
    """The sweep's PrimeNet-family methods (policy type primenet), in its order."""
    return [m["name"] for m in config["methods"] if m["policy_type"] == "primenet"]


@dataclass
class StudyArgs:
    results: str = ""  # a study sweep's results folder (its results.json)


def main(argv: list[str] | None = None) -> str:
    args = draccus.parse(StudyArgs, args=argv)
    if not args.results:
        raise ValueError("--results is required: the study sweep's results folder.")
    path = Path(args.results) / "results.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: tabulate the sweep first (`--table_only=true`).")
    sweep = json.loads(path.read_text())
    source = f"From `{path}` ({sweep.get('command')}, commit {sweep.get('commit')}, {sweep.get('date')})."
    text = render(sweep["results"], primenet_family(sweep["config"]), source)
    (Path(args.results) / "study.md").write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
