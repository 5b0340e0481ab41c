"""Where a shortened paper-protocol run's wall time goes, on the code of one commit, as the sweep runs it.

    python eval/profile_run.py --commit=088e973 --epochs=100 --queues=1
    python eval/profile_run.py --commit=HEAD --epochs=100 --queues=2
    python eval/profile_run.py --config=configs/priming_study_driving.json --benchmark=driving_forward_small \
        --steps=2000 --eval_episodes=10 --datasets=eval/results/priming_study_driving/datasets \
        --label=driving --out=eval/results/throughput

The run is the commit's own ``configs/paper_mujoco.json`` Hopper PrimeNet run (same data, batch, learning
rate, evaluation and checkpoint cadence; or ``--config``'s ``--benchmark``) with ``epochs`` instead of the
protocol's 1000 (or ``steps`` instead of the config's, and fewer evaluation episodes), launched as
``eval/run_pinned.sh`` launches it: in a git worktree of the commit, through its sweep's one-run command.
``--queues=2`` starts a second identical run (the next seed) on the other core at the same time, as the
sweep's two queues do. Every process is sampled by py-spy (``--subprocesses --idle``), and each sample is
put in one phase by the frames on its stack (:data:`PHASES`, first match wins). Writes
``run_profile_<commit>_<queues>q.md/.json`` into ``--out``.

The demonstrations are recorded once per commit (their phase is listed apart: a sweep records once per
benchmark, not per run).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import draccus

from lerobot_primenet.common.provenance import provenance

REPO = Path(__file__).resolve().parents[1]
PINNED_ROOT = Path(os.environ.get("PINNED_ROOT", Path.home() / ".cache/lerobot_primenet/pinned"))


def frame(functions: str, path: str = "") -> str:
    """A regex matching one py-spy frame ``[Class.]function (path:line)`` of ``functions`` (alternatives
    with ``|``), in a file whose path contains ``path``."""
    return rf"^(\w+\.)*({functions}) \([^)]*{path}"


# (phase, regex on one frame); a sample belongs to the first phase that matches any frame of its stack.
# The order puts the narrow phases (evaluation's parts) before the wide ones.
PHASES: list[tuple[str, str]] = [
    ("recording demonstrations", frame("_record_benchmark|record_dataset")),
    (
        "evaluation: env step / reset",
        frame("step|reset", "(gymnasium/envs|gymnasium/wrappers|lerobot_primenet/envs)/"),
    ),
    ("evaluation: policy", frame("select_action")),
    ("evaluation: env build / close", frame("create_envs|close|make_env_pre_post_processors")),
    ("evaluation: checkpoint load", frame("load_checkpoint")),
    ("evaluation: rollout overhead", frame("eval_policy|rollout|evaluate_checkpoint|evaluate_point")),
    ("checkpoint writes", frame("save_checkpoint|save_fast_train_state|update_last_checkpoint")),
    ("checkpoint pruning", frame("prune_checkpoints|rmtree")),
    ("logging", frame("write_log|set_postfix|refresh|display")),
    (
        "sampling (batch + preprocessor)",
        frame("batch|next_indices", "fast_data") + "|" + frame("__call__", "lerobot/processor/"),
    ),
    ("backward", frame("backward|run_backward")),
    ("optimizer step", frame("step|_single_tensor_adam|_multi_tensor_adam|_fused_adam|adam", "torch/optim/")),
    ("gradient clipping", frame("clip_grad_norm_")),
    ("zero_grad", frame("zero_grad")),
    ("forward + loss", frame("forward", "lerobot_primenet/")),
    ("dataset load", frame("make_dataset|open_training_dataset") + "|" + frame("__init__", "fast_data")),
    ("policy / optimizer build", frame("make_policy|make_pre_post_processors|make_optimizer_and_scheduler")),
    ("imports", frame("<module>|_find_and_load|_call_with_frames_removed|exec_module")),
]
COMPILED = [(name, re.compile(pattern)) for name, pattern in PHASES]
# a parent that waits for its training child: its samples are the child's time, counted there
WAITING = re.compile(frame("wait|_wait|communicate|_try_wait|run", r"subprocess\.py"))
# a thread other than a process's main one (tqdm's monitor): idle, not the run's time
OTHER_THREAD = re.compile(frame("_bootstrap", r"threading\.py"))


def phase_of(stack: list[str], phases=COMPILED) -> str:
    """The phase of one sampled stack (outermost frame first) among ``phases`` ((name, compiled regex),
    first match wins); a stack without Python frames is native code outside any Python call (interpreter
    start-up, exit)."""
    if not stack:
        return "native (no Python frame)"
    for name, regex in phases:
        if any(regex.search(f) for f in stack):
            return name
    return "other"


def parse_raw(path: Path, rate: int, phases=COMPILED) -> dict[str, dict]:
    """py-spy's raw (collapsed) output, per process: seconds per phase of ``phases``. A stack starts with one
    ``process PID:"command"`` frame per process above it (the innermost names the sampled process);
    samples of a parent waiting in ``subprocess`` and of other threads are left out."""
    per_process: dict[str, Counter] = {}
    # one sample line per stack, ending with its count; a process started with ``python -c "<script>"``
    # has the script's newlines in its frame, so lines are joined until one ends with a count
    records = re.findall(r"(.*?) (\d+)$", path.read_text(), flags=re.S | re.M)
    for stack_text, count in records:
        stack_text = stack_text.lstrip("\n")
        frames = [f.strip() for f in stack_text.split(";")]
        processes = [f for f in frames if f.startswith("process ")]
        stack = [f for f in frames if not f.startswith("process ")]
        if (stack and OTHER_THREAD.search(stack[0])) or any(WAITING.search(f) for f in stack[-3:]):
            continue
        process = processes[-1] if processes else "process ?"
        per_process.setdefault(process, Counter())[phase_of(stack, phases)] += int(count) / rate
    return {proc: dict(counter) for proc, counter in per_process.items()}


def worktree(commit: str) -> tuple[str, Path]:
    """The commit's short hash and its pinned worktree (made once, as ``eval/run_pinned.sh`` does)."""
    short = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short=7", commit], check=True, capture_output=True, text=True
    ).stdout.strip()
    src = PINNED_ROOT / short
    if not src.exists():
        src.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(src), short], check=True)
    return short, src


def _benchmark_entry(entries: list, benchmark: str, config: str) -> dict:
    """The benchmark of a commit's sweep config whose ``use`` or name contains ``benchmark``, as a dict."""
    for entry in entries:
        entry = {"use": entry} if isinstance(entry, str) else dict(entry)
        if benchmark in str(entry.get("use", entry.get("name", ""))):
            return entry
    raise ValueError(f"{config} has no {benchmark} benchmark.")


def _is_primenet(entry) -> bool:
    return (entry if isinstance(entry, str) else entry.get("use", entry.get("name"))) == "primenet"


def _primenet_entry(entry, seeds: list[int]) -> dict:
    return {**({"use": entry} if isinstance(entry, str) else entry), "seeds": seeds}


def profile_config(src: Path, out: Path, args: ProfileArgs, seeds: list[int]) -> Path:
    """The commit's sweep config (``args.config``) with only ``args.benchmark``'s PrimeNet runs of
    ``seeds``, shortened to ``args.epochs`` epochs (or ``args.steps`` steps and ``args.eval_episodes``
    episodes per evaluation), written inside the worktree (its ``use`` references resolve against the
    commit's own pieces)."""
    paper = json.loads((src / args.config).read_text())
    bench = _benchmark_entry(paper["benchmarks"], args.benchmark, args.config)
    if args.steps:
        paper["steps"] = args.steps
    else:
        bench["epochs"] = args.epochs
    if args.eval_episodes:
        paper["eval_episodes"] = args.eval_episodes
    config = {
        **paper,
        "out": str(out),
        "seeds": seeds,
        "benchmarks": [bench],
        # every method stays (the benchmark's overrides name them); the runs are picked by name later
        "methods": [_primenet_entry(m, seeds) if _is_primenet(m) else m for m in paper["methods"]],
    }
    path = src / "configs" / f"profile_{out.name}.json"
    path.write_text(json.dumps(config, indent=2))
    return path


def run_commands(src: Path, config: Path, out: Path, python: str) -> list[list[str]]:
    """The sweep's one-run commands for the config (its own ``--print_commands``, either CLI dialect)."""
    sweep = (src / "lerobot_primenet/bench/sweep.py").read_text()
    if "class SweepArgs" in sweep:
        listing = [f"--config={config}", f"--out={out}", "--print_commands=true"]
    else:
        listing = [str(config), "--out", str(out), "--print-commands"]
    printed = subprocess.run(
        [python, "-m", "lerobot_primenet.bench.sweep", *listing],
        cwd=src,
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    ).stdout
    commands = [line.split() for line in printed.splitlines() if line.strip()]
    # a run's last three words are its benchmark, method and seed (bare, or as --benchmark= ...)
    words = [[re.sub(r"^--(benchmark|method|seed)=", "", w) for w in c[-3:]] for c in commands]
    return [c for c, (_, method, _) in zip(commands, words, strict=True) if method == "primenet"]


def run_environment(src: Path, python: str) -> dict[str, str]:
    """The environment the commit's sweep gives a run's processes (its ``RUN_ENVIRONMENT``, where it has
    one) on top of this one's, as its pinned runner launches them."""
    printed = subprocess.run(
        [
            python,
            "-c",
            "import json; from lerobot_primenet.bench.run import RUN_ENVIRONMENT as e; print(json.dumps(e))",
        ],
        cwd=src,
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )
    extra = json.loads(printed.stdout) if printed.returncode == 0 else {}
    return {**os.environ, "HF_HUB_OFFLINE": "1", **extra}


def train_rate(run_folder: Path) -> float:
    """Steps per second of the run's training loop from its log (steps between the first and last logged
    rows over the time between them: start-up and the first row are left out)."""
    import csv

    with open(run_folder / "train/train_log.csv", newline="") as log:
        rows = list(csv.DictReader(log))
    first, last = rows[0], rows[-1]
    return (float(last["step"]) - float(first["step"])) / (float(last["time_s"]) - float(first["time_s"]))


@dataclass
class ProfileArgs:
    """Profile one shortened PrimeNet protocol run of ``commit`` (alone or beside a second)."""

    commit: str = "HEAD"
    config: str = "configs/paper_mujoco.json"  # the commit's sweep config
    benchmark: str = "hopper_noisy_velocity"  # its benchmark whose PrimeNet run is profiled
    epochs: int = 100  # the protocol's 1000 epochs shortened (313 steps each; a multiple of 10)
    steps: int = 0  # instead of epochs: the config's steps shortened to this many (0 = use epochs)
    eval_episodes: int = 0  # episodes per evaluation suite (0 = the config's)
    datasets: str = ""  # an already recorded datasets folder of the config, copied instead of recording
    queues: int = 1  # runs at once (1: alone; 2: beside a second identical run, the next seed)
    rate: int = 50  # py-spy samples per second per process
    core: int = 0  # the first run's core (run k gets core + k); two profiles started together take 0 and 1
    # the profile's name after the commit (default "<queues>q"), e.g. "beside_088e973" for a profile made
    # while another commit's profile ran on the other core
    label: str = ""
    work: str = "outputs/run_profile"  # run folders and raw profiles (not committed)
    out: str = "eval/results/run_profile"  # the committed tables


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(ProfileArgs, args=argv)
    python = sys.executable
    short, src = worktree(args.commit)
    work = (REPO / args.work / short).resolve()
    label = args.label or f"{args.queues}q"
    run_out = work / label
    shutil.rmtree(run_out, ignore_errors=True)
    datasets = work / "datasets"
    seeds = list(range(args.queues))
    config = profile_config(src, run_out, args, seeds)
    commands = run_commands(src, config, run_out, python)
    if len(commands) != args.queues:
        raise RuntimeError(f"Expected {args.queues} runs, the sweep lists {len(commands)}: {commands}")
    if args.datasets:  # the sweep's own recording (the same seeded episodes)
        shutil.copytree(REPO / args.datasets, run_out / "datasets")
    elif datasets.exists():  # recorded by an earlier profile of this commit: the same seeded episodes
        shutil.copytree(datasets, run_out / "datasets")
    else:  # record first, alone, so that recording is not inside any run's profile
        record = (
            "from lerobot_primenet.bench.sweep import SweepConfig, prepare_dataset\n"
            f"cfg = SweepConfig.load({str(config)!r})\n"
            "[prepare_dataset(cfg, b, cfg.method('primenet')) for b in cfg.benchmarks]\n"
        )
        subprocess.run([python, "-c", record], cwd=src, check=True, env={**os.environ, "HF_HUB_OFFLINE": "1"})
        shutil.copytree(run_out / "datasets", datasets)
    environment = run_environment(src, python)
    load_start = os.getloadavg()
    processes, start = [], time.perf_counter()
    for k, command in enumerate(commands):
        raw = run_out / f"profile_seed{k}.txt"
        spy = [
            str(Path(sys.executable).parent / "py-spy"),
            "record",
            "--subprocesses",
            "--idle",
            "--nonblocking",
            "-r",
            str(args.rate),
        ]
        spy += ["--format", "raw", "-o", str(raw), "--", *command]
        log = open(run_out / f"sweep_seed{k}.log", "w")
        pin = ["taskset", "-c", str((args.core + k) % (os.cpu_count() or 1))]
        processes.append(
            (
                raw,
                subprocess.Popen(
                    [*pin, *spy], cwd=src, stdout=log, stderr=subprocess.STDOUT, env=environment
                ),
            )
        )
    walls = []
    for _, process in processes:
        if process.wait() != 0:
            raise RuntimeError(f"A profiled run failed: see {run_out}")
        walls.append(time.perf_counter() - start)
    load_end = os.getloadavg()
    rows = []
    for k, (raw, _) in enumerate(processes):
        run_folder = next(run_out.glob(f"runs/*/primenet/seed{k}"))
        metrics = json.loads((run_folder / "metrics.json").read_text())
        phases: Counter = Counter()
        for per_phase in parse_raw(raw, args.rate).values():
            phases.update(per_phase)
        steps = metrics["step"]
        rate = train_rate(run_folder)
        rows.append(
            {
                "seed": k,
                "wall_s": walls[k],
                "steps": steps,
                "loop_steps_per_s": rate,
                "wall_over_loop": walls[k] / (steps / rate),
                "train_s": metrics["train_s"],
                "eval_s": metrics["eval_s"],
                "phases_s": dict(sorted(phases.items(), key=lambda kv: -kv[1])),
            }
        )
    write_profile(Path(args.out), short, label, args, rows, load_start, load_end)


def write_profile(
    out: Path, short: str, label: str, args: ProfileArgs, rows: list[dict], load_start, load_end
) -> None:
    """``run_profile_<commit>_<label>.md/.json``: per run, wall time, loop rate and seconds per phase."""
    meta = provenance("python eval/profile_run.py")
    meta.update(profiled_commit=short, label=label, queues=args.queues, epochs=args.epochs)
    meta.update(
        config=args.config, benchmark=args.benchmark, steps=args.steps, eval_episodes=args.eval_episodes
    )
    meta["load_start"] = load_start
    meta["load_end"] = load_end
    phases = list(dict.fromkeys(p for row in rows for p in row["phases_s"]))
    lines = [
        f"# Run profile: {args.benchmark} PrimeNet, "
        + (f"{args.steps} steps" if args.steps else f"{args.epochs} epochs")
        + (f", {args.eval_episodes} episodes per evaluation suite" if args.eval_episodes else "")
        + f", commit {short}, {label}",
        "",
        f"Load average (1/5/15 min) at start {load_start}, at end {load_end}.",
        "",
        "| | " + " | ".join(f"seed {r['seed']}" for r in rows) + " |",
        "|---|" + "---|" * len(rows),
    ]
    for key, row_name in [
        ("wall_s", "wall s (whole run)"),
        ("steps", "steps"),
        ("loop_steps_per_s", "training loop steps/s (its log)"),
        ("wall_over_loop", "wall / (steps / loop rate)"),
        ("train_s", "train_s (trained.json)"),
        ("eval_s", "eval_s (metrics.json)"),
    ]:
        lines.append(f"| {row_name} | " + " | ".join(f"{r[key]:.4g}" for r in rows) + " |")
    for phase in phases:
        lines.append(
            f"| {phase} s | " + " | ".join(f"{r['phases_s'].get(phase, 0):.1f}" for r in rows) + " |"
        )
    out.mkdir(parents=True, exist_ok=True)
    name = f"run_profile_{short}_{label}"
    text = "\n".join(lines) + f"\n\n`{meta['command']}` at commit {meta['commit']}, {meta['date']}\n"
    (out / f"{name}.md").write_text(text)
    (out / f"{name}.json").write_text(json.dumps({**meta, "runs": rows}, indent=2))
    print(text)


if __name__ == "__main__":
    main()
