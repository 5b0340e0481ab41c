"""Sweeps of benchmark x method x seed: record data, train (fast path), evaluate, tabulate.

    primenet-bench --config=configs/bench_small.json                      # run what is missing, then tabulate
    primenet-bench --config=configs/bench_small.json --print_commands=true  # one line per missing run
    primenet-bench --config=configs/bench_small.json --benchmark=B --method=M --seed=S  # one run
    primenet-bench --config=configs/bench_small.json --out=outputs/mine     # results elsewhere
    primenet-bench --config=configs/bench_small.json --table_only=true      # tabulate what is done

(``python -m lerobot_primenet.bench.sweep`` is the same command.) Every run is one independent command
(``--benchmark --method --seed``), so a cluster scheduler (a SLURM array, Ray) can spread a sweep over
machines; locally ``--jobs`` runs at most that many at once (default: the core count). A
run writes ``config.json``, ``run.log``, its checkpoint and ``metrics.json`` under
``<out>/runs/<benchmark>/<method>/seed<k>/``; a run whose ``metrics.json`` exists is never redone, and
with ``checkpoint_every`` (or ``eval_points`` > 1) one stopped in the middle of training resumes from its
last checkpoint. With ``eval_points`` > 1 a run is evaluated at that many evenly spaced checkpoints
(``evaluations.json``) and scored on the mean of the last ``score_last``. Demonstration datasets are
recorded once per benchmark under ``<out>/datasets/``. The config file's format is described in
:mod:`lerobot_primenet.bench.config`, one run in :mod:`~lerobot_primenet.bench.run`, the table and plots
in :mod:`~lerobot_primenet.bench.report`.
"""

from __future__ import annotations

import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import draccus
from tqdm import tqdm

from .config import SweepConfig, dataset_name, run_dir
from .report import aggregate
from .run import prepare_dataset, run_command, run_environment, run_one


def missing_runs(cfg: SweepConfig) -> list[tuple[str, str, int]]:
    """(benchmark, method, seed) of every run without ``metrics.json``, in the sweep's order, except that
    runs with an "equal_compute" budget come after all others (their budget is other runs' time)."""
    runs = [
        (b.name, m, s)
        for b in cfg.benchmarks
        for m in cfg.methods
        for s in cfg.seeds_of(m)
        if not (run_dir(cfg, b.name, m.name, s) / "metrics.json").exists()
    ]
    runs.sort(key=lambda run: run[1].budget == "equal_compute")  # stable: the order within each wave stays
    return [(bench, method.name, seed) for bench, method, seed in runs]


def sweep(cfg_path: str | Path, jobs: int | None = None, out: str | Path | None = None) -> dict:
    """Record the datasets, run every missing run (``jobs`` at a time) and tabulate; failed runs are
    reported together at the end, after the table of the finished ones."""
    cfg = SweepConfig.load(cfg_path, out)
    for bench in cfg.benchmarks:
        for method in {dataset_name(bench, m): m for m in cfg.methods}.values():
            prepare_dataset(cfg, bench, method)
    todo = missing_runs(cfg)
    workers = jobs or cfg.jobs or os.cpu_count() or 1
    failed = []
    with tqdm(total=len(todo), desc=f"sweep ({workers} parallel)", unit="run") as progress:

        def launch(run):
            result = subprocess.run(
                run_command(cfg_path, *run, out=out), capture_output=True, text=True, env=run_environment()
            )
            if result.returncode != 0:
                failed.append(
                    f"{'/'.join(map(str, run))}: see {run_dir(cfg, *run) / 'run.log'}\n{result.stderr[-1500:]}"
                )
            progress.update()

        timed = [run for run in todo if cfg.method(run[1]).budget == "equal_compute"]
        for wave in ([run for run in todo if run not in timed], timed):  # references first, then the timed
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(launch, wave))
    table = aggregate(cfg, cfg_path)
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(todo)} runs failed:\n" + "\n".join(failed))
    return table


@dataclass
class SweepArgs:
    """What to do with a sweep config: run what is missing, one run, its commands, or its table."""

    config: str = ""  # the sweep's config file, e.g. configs/bench_small.json
    out: str | None = None  # results folder; None = the config's `out`
    jobs: int | None = None  # runs at once; None = the config's `jobs` (0: the core count)
    table_only: bool = False  # tabulate the finished runs, run nothing (no data either)
    print_commands: bool = False  # print one command per missing run, run nothing
    # one run (all three given): benchmark and method names of the config, and the seed
    benchmark: str | None = None
    method: str | None = None
    seed: int | None = None


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(SweepArgs, args=argv)
    if not args.config:
        raise ValueError("--config is required: a sweep config file such as configs/bench_small.json.")
    one_run = (args.benchmark, args.method, args.seed)
    if any(v is not None for v in one_run) and any(v is None for v in one_run):
        raise ValueError("One run needs all of --benchmark, --method and --seed.")
    cfg = SweepConfig.load(args.config, args.out)
    if args.table_only:
        aggregate(cfg, args.config)
        print((Path(cfg.out) / "table.md").read_text())
    elif args.seed is not None:
        import torch

        # One run = one core, like its training subprocess (OMP_NUM_THREADS=1): runs fill the cores side by
        # side, and runs whose evaluations each use torch's default thread pool spin against each other.
        torch.set_num_threads(1)
        print(json.dumps(run_one(cfg, args.benchmark, args.method, args.seed)))
    elif args.print_commands:
        for run in missing_runs(cfg):
            print(" ".join(run_command(args.config, *run, out=args.out)))
    else:
        sweep(args.config, args.jobs, args.out)
        print((Path(cfg.out) / "table.md").read_text())


if __name__ == "__main__":
    main()
