"""How much each checkpoint's action varies with its input: a collapse check for a sweep's runs.

A policy whose regulariser wins over its BC loss can end up answering every observation with the same
action; closed-loop success then says more about the task than about the policy (on the urban corridor
a constant slow creep with the wheel straight finishes most routes: success does not count red lights).
This command feeds each run's checkpoint the same demonstration windows and reports, per action
dimension, the std of the policy's actions divided by the std of the demonstrated actions: 0 is a
constant policy, about 1 varies as much as the demonstrator.

    python eval/action_spread.py --config=configs/bench_driving.json --methods='[palr, vanilla_bc, primenet]'

Only finished runs whose checkpoint exists under the sweep's folder are reported (checkpoints are not
committed); the table says which seeds those are.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import torch
from tqdm import tqdm

from ..common.provenance import write_stamped_result
from ..common.tables import markdown_lines
from .config import SweepConfig, dataset_name, dataset_root, run_dir
from .copycat_diagnostics import checkpoint_of, demonstrations, parse_runs_args

COLUMNS = ["benchmark", "method", "seed", "spread per dim", "mean action"]


def action_spread(actions: torch.Tensor, demonstrated: torch.Tensor) -> list[float]:
    """Per dimension: std of the policy's actions (N, A) over the std of the demonstrated ones (N, A)."""
    return (actions.std(0) / (demonstrated.std(0) + 1e-8)).tolist()


def spread_of_run(checkpoint: Path, dataset, samples: int, seed: int) -> dict:
    from ..diagnostics import (
        actions_after_history,
        load_checkpoint,
        observation_keys,
        sample_windows,
    )

    policy, preprocessor, postprocessor = load_checkpoint(checkpoint)
    if hasattr(policy.config, "n_action_steps"):
        policy.config.n_action_steps = 1  # the action of this window, not one queued from an earlier chunk
    policy.eval()
    windows = sample_windows(dataset, policy, samples, seed)
    keys = observation_keys(policy)
    n_obs = windows[keys[0]].shape[1]
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        frames = [{key: windows[key][:, t] for key in keys} for t in range(n_obs)]
        actions = actions_after_history(policy, preprocessor, postprocessor, frames)
    return {
        "samples": int(actions.shape[0]),
        "spread_per_dim": action_spread(actions, windows["action"][:, -1]),
        "mean_action": actions.mean(0).tolist(),
    }


def main(argv: list[str] | None = None) -> str:
    args = parse_runs_args(argv, samples=300)
    cfg = SweepConfig.load(args.config)
    benches = [b for b in cfg.benchmarks if args.benchmarks is None or b.name in args.benchmarks]
    methods = [m for m in cfg.methods if args.methods is None or m.name in args.methods]
    runs = [(b, m, s) for b in benches for m in methods for s in cfg.seeds]
    results: dict = {}
    lines = [
        f"Action spread of `{args.config}`'s available checkpoints: std of the policy's actions over "
        f"{args.samples} demonstration windows / std of the demonstrated actions, per action dimension "
        "(0 = a constant policy)",
        "",
    ]
    rows = []
    for bench, method, seed in tqdm(runs, desc="action spread", unit="run"):
        checkpoint = checkpoint_of(run_dir(cfg, bench.name, method.name, seed))
        if checkpoint is None:
            continue
        dataset = demonstrations(
            f"local/{dataset_name(bench, method)}", str(dataset_root(cfg, bench, method))
        )
        report = spread_of_run(checkpoint, dataset, args.samples, seed)
        results.setdefault(bench.name, {}).setdefault(method.name, {})[str(seed)] = report
        spread = ", ".join(f"{v:.3f}" for v in report["spread_per_dim"])
        mean = ", ".join(f"{v:.3f}" for v in report["mean_action"])
        rows.append([bench.name, method.name, seed, spread, mean])
    lines += markdown_lines(pd.DataFrame(rows, columns=COLUMNS))
    results_dir = Path(args.results or f"eval/results/action_spread_{Path(args.config).stem}")
    return write_stamped_result(results_dir, "python eval/action_spread.py", argv, results, lines)


if __name__ == "__main__":
    main()
