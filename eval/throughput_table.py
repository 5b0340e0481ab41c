"""The throughput speed table, from the committed run profiles and step benchmark.

    python eval/throughput_table.py [--before=088e973] [--after=COMMIT]

Reads ``eval/results/run_profile/run_profile_<commit>_<label>.json`` (``eval/profile_run.py``),
``eval/results/throughput/step_speed.json`` (``eval/bench_step.py``) and the env-step benchmarks'
results (frozen finished sub-envs, the corridor's road network, MetaWorld frames) and writes
``eval/results/throughput/speed_table.md``: the targets of the throughput work against what was measured,
each a ratio measured in one run, and where each profiled run's wall time went, before and after.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd

from lerobot_primenet.common.tables import markdown_lines

RESULTS = Path(__file__).resolve().parent / "results"


@dataclass
class SpeedTableArgs:
    before: str = "088e973"  # the commit of the committed protocol runs
    after: str = (
        ""  # the profiled commit with the changes (default: the one profiled commit that is not before)
    )
    # labels whose two profiles (before, after) were made back to back on the same machine: the only
    # ones whose speed-up is the code's (a profile from another session measures that machine too)
    paired: list[str] = field(default_factory=lambda: ["alone_pair", "beside_protocol_run"])
    # the full protocol run made at `after` (its trained.json and metrics.json) and the committed ones
    protocol_run: str = str(RESULTS / "throughput/protocol_run/runs/hopper_noisy_velocity/primenet/seed0")
    committed_protocol: str = str(RESULTS / "paper_mujoco/runs/hopper_noisy_velocity/primenet")
    profiles: str = str(RESULTS / "run_profile")
    step_speed: str = str(RESULTS / "throughput/step_speed.json")
    # env-step benchmarks (eval/bench_eval_freeze.py, eval/bench_driving_network.py, eval/bench_metaworld_render.py)
    eval_freeze: str = str(RESULTS / "eval_freeze_driving_forward_small.json")
    driving_network: str = str(RESULTS / "throughput/driving_network.json")
    metaworld_render: str = str(RESULTS / "throughput/metaworld_render.json")
    # profiles of other benchmarks' shortened runs (eval/profile_run.py --config=... --out=eval/results/throughput)
    other_profiles: str = str(RESULTS / "throughput")
    out: str = str(RESULTS / "throughput/speed_table.md")


def profile_label(record: dict) -> str:
    """A profile's label: its own, or ``<queues>q`` for a profile written before labels existed."""
    return record.get("label") or f"{int(record['queues'])}q"


def load_profiles(folder: Path) -> dict[tuple[str, str], dict]:
    """(commit, label) -> the profile's record."""
    found = {}
    for path in sorted(folder.glob("run_profile_*.json")):
        record = json.loads(path.read_text())
        found[(record["profiled_commit"], profile_label(record))] = record
    return found


def mean_over_runs(record: dict, key: str) -> float:
    return float(pd.Series([run[key] for run in record["runs"]]).mean())


def phase_table(profiles: dict[tuple[str, str], dict]) -> pd.DataFrame:
    """Seconds per phase (mean over a profile's runs), one column per (commit, label)."""
    columns = {}
    for (commit, label), record in sorted(profiles.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        phases = pd.DataFrame([run["phases_s"] for run in record["runs"]]).fillna(0.0).mean()
        columns[f"{commit}, {label}"] = phases
    table = pd.DataFrame(columns).fillna(0.0)
    return table.sort_values(table.columns[-1], ascending=False).round(1)


def step_rows(step: dict) -> list[dict]:
    reported = [
        ("fast_path_over_bare_foreach", "fast path step / bare eager loop with foreach Adam"),
        (
            "fast_path_over_bare_fused",
            "fast path step / bare eager loop with fused Adam (the preset's kernel)",
        ),
        ("fast_path_over_per_step_data", "fast path step / the same loop preparing each batch on its own"),
    ]
    return [
        {
            "target": "fast path step / bare eager loop (torch's default Adam)",
            "bar": ">= 0.95",
            "measured": f"{step['fast_path_over_bare']:.2f}",
            "where": "step_speed.md",
        },
        *(
            {"target": target, "bar": "(reported)", "measured": f"{step[key]:.2f}", "where": "step_speed.md"}
            for key, target in reported
            if key in step
        ),
    ]


def env_rows(args: SpeedTableArgs) -> list[dict]:
    """The evaluation-side changes, each against the driving bar (an evaluation of 300 routes >= 3x faster,
    same outcomes) or reported: frozen finished sub-envs, the corridor's road network, MetaWorld frames
    without reflections. The driving ones multiply, the policy's and LeRobot's shares stay."""
    rows = []
    freeze = json.loads(Path(args.eval_freeze).read_text())
    rows.append(
        {
            "target": f"driving evaluation, CPU s: LeRobot's vector env / frozen finished sub-envs ({freeze['suite']})",
            "bar": "(reported: in before the throughput issue)",
            "measured": f"{freeze['base_over_frozen']:.2f} (same outcomes: {freeze['episode_metrics_identical']})",
            "where": Path(args.eval_freeze).with_suffix(".md").name,
        }
    )
    network = pd.DataFrame(json.loads(Path(args.driving_network).read_text())["rows"]).set_index("traffic")
    rows.append(
        {
            "target": "driving env steps: highway-env's road network / the corridor's (empty, regular, dense)",
            "bar": ">= 3 (an evaluation of 300 routes, same outcomes)",
            "measured": " / ".join(f"{r:.2f}" for r in network["ratio"])
            + f" (same routes: {bool(network['same frames, rewards and outcomes'].all())})",
            "where": "driving_network.md",
        }
    )
    for path in sorted(Path(args.other_profiles).glob("run_profile_*.json")):
        record = json.loads(path.read_text())
        run = record["runs"][0]
        rows.append(
            {
                "target": f"shortened {record['benchmark']} PrimeNet run ({run['steps']} steps) wall / "
                f"(steps / loop rate), {record['profiled_commit']}",
                "bar": "(reported)",
                "measured": f"{run['wall_over_loop']:.2f} ({run['loop_steps_per_s']:.1f} loop steps/s)",
                "where": path.with_suffix(".md").name,
            }
        )
    render = pd.DataFrame(json.loads(Path(args.metaworld_render).read_text())["rows"])
    rows.append(
        {
            "target": "metaworld_small env steps: reflections on / off (" + ", ".join(render["task"]) + ")",
            "bar": "(reported)",
            "measured": " / ".join(f"{r:.2f}" for r in render["on / off"])
            + f" (same frames: {bool(render['same frames and states'].all())})",
            "where": "metaworld_render.md",
        }
    )
    return rows


def profile_rows(
    profiles: dict[tuple[str, str], dict], before: str, after: str, paired: list[str]
) -> list[dict]:
    """Each profile's wall / (steps / loop rate), and the before -> after speed-ups of the ``paired``
    labels (two profiles made back to back, the same conditions)."""
    rows = []
    for (commit, label), record in sorted(profiles.items(), key=lambda kv: (kv[0][1], kv[0][0] != before)):
        if commit not in (before, after):
            continue
        rows.append(
            {
                "target": f"shortened protocol run wall / (steps / loop rate), {label}, {commit}",
                "bar": "<= 1.5" if commit == after else "(before)",
                "measured": f"{mean_over_runs(record, 'wall_over_loop'):.2f}",
                "where": f"run_profile_{commit}_{label}.md",
            }
        )
    for label in paired:
        old, new = profiles.get((before, label)), profiles.get((after, label))
        if not (old and new):
            continue
        for key, name in (("wall_s", "whole run"), ("loop_steps_per_s", "training loop steps/s")):
            ratio = mean_over_runs(old, key) / mean_over_runs(new, key)
            rows.append(
                {
                    "target": f"{name}, {after} over {before}, {label} (speed-up)",
                    "bar": "(reported)",
                    "measured": f"{ratio if key == 'wall_s' else 1 / ratio:.2f}x",
                    "where": "both profiles",
                }
            )
    return rows


def protocol_rows(run: Path, committed: Path, after: str) -> list[dict]:
    """The full protocol run at ``after`` against the committed runs' training time (their seed 0 and
    their mean), and its score against theirs at seed 0: the same seed, so near the same number."""
    if not (run / "metrics.json").exists():
        return []
    trained, metrics = (json.loads((run / name).read_text()) for name in ("trained.json", "metrics.json"))
    theirs = {p.parent.name: json.loads(p.read_text()) for p in sorted(committed.glob("seed*/metrics.json"))}
    mean_s = pd.Series([m["train_s"] for m in theirs.values()]).mean()
    rows = [
        {
            "target": f"full Hopper PrimeNet protocol run (313,000 steps), train s at {after}, seed 0",
            "bar": "(reported)",
            "measured": f"{trained['train_s']:.0f} (+ {metrics['eval_s']:.0f} s of evaluation)",
            "where": run.relative_to(RESULTS.parent.parent).as_posix(),
        },
        {
            "target": f"the committed runs' train s (commit {theirs['seed0'].get('commit', '?')}): seed 0 / mean of "
            f"{len(theirs)} seeds",
            "bar": "(reported)",
            "measured": f"{theirs['seed0']['train_s']:.0f} / {mean_s:.0f}",
            "where": committed.relative_to(RESULTS.parent.parent).as_posix(),
        },
        {
            "target": "seed 0's score (mean return of the last 3 evaluations): new run / committed run",
            "bar": "(reported)",
            "measured": f"{metrics['avg_return']:.1f} / {theirs['seed0']['avg_return']:.1f}",
            "where": "both metrics.json",
        },
    ]
    return rows


def main(argv: list[str] | None = None) -> str:
    args = draccus.parse(SpeedTableArgs, args=argv)
    profiles = load_profiles(Path(args.profiles))
    commits = sorted({c for c, _ in profiles} - {args.before})
    if not args.after and len(commits) > 1:
        raise ValueError(
            f"Profiles of several commits besides {args.before}: {commits}; name one with --after."
        )
    after = args.after or (commits[0] if commits else "")
    step = json.loads(Path(args.step_speed).read_text())
    rows = (
        step_rows(step)
        + profile_rows(profiles, args.before, after, args.paired)
        + protocol_rows(Path(args.protocol_run), Path(args.committed_protocol), after)
        + env_rows(args)
    )
    lines = [
        "# Throughput: targets and measured ratios",
        "",
        "Each ratio is measured in one run (the step benchmark's interleaved rounds; a profile's own wall",
        "time against its own training log). Profiles: a `paper_mujoco` Hopper PrimeNet run shortened to",
        "100 epochs, launched as the pinned runner launches it. Speed-ups old -> new only for the profiles",
        f"made back to back on one machine ({', '.join(args.paired)}): machines and their load differ between",
        "sessions by more than the code does.",
        "",
        *markdown_lines(pd.DataFrame(rows)),
        "",
        "## Seconds per phase (mean over a profile's runs; py-spy samples of every process)",
        "",
        *markdown_lines(phase_table(profiles).reset_index(names="phase")),
        "",
        f"`python eval/throughput_table.py` from {', '.join(sorted(p.name for p in Path(args.profiles).glob('*.json')))}"
        f", {Path(args.step_speed).name} and the env-step results "
        f"({', '.join(Path(p).name for p in (args.eval_freeze, args.driving_network, args.metaworld_render))})",
    ]
    text = "\n".join(lines) + "\n"
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
