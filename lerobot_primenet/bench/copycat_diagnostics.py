"""The copycat diagnostics over a benchmark sweep's trained runs, tabulated as mean ± std over seeds.

    python eval/copycat_diagnostics.py --config=configs/bench_driving_small.json
    python eval/copycat_diagnostics.py --config=configs/bench_mujoco.json --benchmarks='[hopper_positions_only]' \\
        --methods='[vanilla_bc, primenet, fca, palr]' --samples=1000

For every finished run of the sweep (its checkpoint under ``<out>/runs/<benchmark>/<method>/seed<k>/``)
this runs :func:`lerobot_primenet.diagnostics.run_diagnostics` on the benchmark's own demonstration
dataset: do(x) (history replaced by copies of the current frame; on driving also the paper's
flip-to-brake fraction, from the recorded ``expert.state`` speed), do(zeta) for PrimeNet, and the linear
probe of the previous action from the history embedding. One JSON per run under
``<out>/diagnostics/`` (a run already diagnosed on the same number of windows is not redone); the
table goes to ``eval/results/diagnostics_<sweep>/`` (``--results=<folder>`` to change).
"""

from __future__ import annotations

import functools
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
from tqdm import tqdm

from ..common.provenance import write_stamped_result
from ..common.tables import markdown_lines, mean_pm_std
from .config import SweepConfig, dataset_name, dataset_root, run_dir

# report key -> column title; a column is shown when any run has the key
COLUMNS = {
    "dox_action_change": "do(x) action change (/ std)",
    "dox_flip_to_brake_fraction": "do(x) flip to brake %",
    "dozeta_effect": "do(zeta) effect",
    "probe_r2_prev_action_from_embedding": "probe R² a(t-1) from embedding",
    "probe_r2_speed_from_embedding": "probe R² speed from embedding",
}
PERCENT = {"dox_flip_to_brake_fraction"}


def checkpoint_of(run: Path) -> Path | None:
    """The final checkpoint of a finished (evaluated) run: fast_train's ``checkpoints/last``, or DAgger's
    ``pretrained_model``. None while the run is still training: its ``last`` is an intermediate one, and a
    report made on it would be kept as the finished run's."""
    if not (run / "metrics.json").exists():
        return None
    for candidate in (run / "train/checkpoints/last/pretrained_model", run / "train/pretrained_model"):
        if (candidate / "config.json").exists():
            return candidate
    return None


@functools.cache
def demonstrations(repo_id: str, root: str):
    """Each benchmark's demonstrations are loaded once, not once per method and seed."""
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset(repo_id, root=root)


def diagnose_run(cfg: SweepConfig, bench, method, seed: int, samples: int, out: Path) -> dict | None:
    from ..diagnostics import DIAGNOSTICS_VERSION, load_checkpoint, run_diagnostics

    run = run_dir(cfg, bench.name, method.name, seed)
    if not (run / "metrics.json").exists():  # not run, or still training
        return None
    report_path = out / bench.name / method.name / f"seed{seed}.json"
    cached = json.loads(report_path.read_text()) if report_path.exists() else None
    # A report made on another number of windows is redone, so that the table's header is true; one made
    # before the diagnostics' last new measurement is redone where the checkpoint is here, else kept.
    same_windows = cached is not None and cached.get("samples") == samples
    if same_windows and cached.get("diagnostics_version", 1) >= DIAGNOSTICS_VERSION:
        return cached
    checkpoint = checkpoint_of(run)
    if checkpoint is None:
        if same_windows:
            return cached
        if cached is not None:  # checkpoints are not committed: dropping the row would lose a result
            raise SystemExit(
                f"{report_path} was made on {cached.get('samples')} windows and its run's checkpoint is "
                f"not here to redo it on {samples}: pass --samples {cached.get('samples')}."
            )
        return None
    policy, preprocessor, postprocessor = load_checkpoint(checkpoint)
    dataset = demonstrations(
        f"local/{dataset_name(bench, method)}",
        str(dataset_root(cfg, bench, method)),
    )
    options = bench.env_task.diagnostics_options
    report = run_diagnostics(policy, preprocessor, postprocessor, dataset, samples, seed, **options)
    report_path.parent.mkdir(parents=True, exist_ok=True)
    report = {"checkpoint": str(checkpoint), "diagnostics_version": DIAGNOSTICS_VERSION, **report}
    report_path.write_text(json.dumps(report, indent=2))
    return report


def cell(values: list[float], key: str) -> str:
    """Mean ± std over seeds (ddof=1; the mean alone for one seed), in percent for the PERCENT keys."""
    scale = 100.0 if key in PERCENT else 1.0
    digits = 0 if key in PERCENT else 2
    array = np.array(values) * scale
    return mean_pm_std(array.mean(), array.std(ddof=1) if len(array) > 1 else None, digits)


def benchmark_lines(bench_name: str, per_method: dict[str, list[dict]]) -> list[str]:
    """One benchmark's table: a row per method, a column per diagnostic that any of its runs has."""
    keys = [k for k in COLUMNS if any(k in r for reports in per_method.values() for r in reports)]
    own = np.mean([r["probe_r2_prev_action_from_current_action"] for rs in per_method.values() for r in rs])
    rows = [
        [name, len(reports)]
        + [cell([r[k] for r in reports], k) if all(k in r for r in reports) else None for k in keys]
        for name, reports in per_method.items()
    ]
    return [
        "",
        f"**{bench_name}** (R² of a(t-1) from a(t) alone, the data's own copycat signal: {own:.2f})",
        "",
        *markdown_lines(pd.DataFrame(rows, columns=["method", "seeds", *(COLUMNS[k] for k in keys)])),
    ]


@dataclass
class SweepRunsArgs:
    """Which of a sweep's finished runs to look at, and where the table goes."""

    config: str = ""  # the sweep's config file, e.g. configs/bench_driving_small.json
    benchmarks: list[str] | None = None  # None = all of the sweep's
    methods: list[str] | None = None  # None = all of the sweep's
    samples: int = 1000  # demonstration windows per run
    results: str | None = None  # the table's folder; None = eval/results/<command>_<sweep>


def parse_runs_args(argv: list[str] | None, samples: int) -> SweepRunsArgs:
    """:class:`SweepRunsArgs` from ``argv`` (None: the process's command line), ``samples`` windows per run
    by default."""
    flags = sys.argv[1:] if argv is None else argv
    args = draccus.parse(SweepRunsArgs, args=["--samples", str(samples), *flags])
    if not args.config:
        raise ValueError("--config is required: the sweep config whose runs to read.")
    return args


def main(argv: list[str] | None = None) -> str:
    args = parse_runs_args(argv, samples=1000)
    cfg = SweepConfig.load(args.config)
    benches = [b for b in cfg.benchmarks if args.benchmarks is None or b.name in args.benchmarks]
    methods = [m for m in cfg.methods if args.methods is None or m.name in args.methods]
    out = Path(cfg.out) / "diagnostics"
    results: dict = {}
    runs = [(b, m, s) for b in benches for m in methods for s in cfg.seeds]
    for bench, method, seed in tqdm(runs, desc="diagnostics", unit="run"):
        report = diagnose_run(cfg, bench, method, seed, args.samples, out)
        if report is not None:
            results.setdefault(bench.name, {}).setdefault(method.name, []).append(report)
    lines = [
        f"Copycat diagnostics of `{args.config}`'s runs, mean ± std over seeds {cfg.seeds} "
        f"({args.samples} windows of each benchmark's demonstrations per run)",
    ]
    for bench_name, per_method in results.items():
        lines += benchmark_lines(bench_name, per_method)
    results_dir = Path(args.results or f"eval/results/diagnostics_{Path(args.config).stem}")
    return write_stamped_result(results_dir, "python eval/copycat_diagnostics.py", argv, results, lines)


if __name__ == "__main__":
    main()
