"""Which size of a stock LeRobot policy can be trained to convergence on this machine.

    python eval/bench_stock_sizes.py --config=configs/stock_anchors.json \\
        --benchmark=hopper_noisy_velocity --method=lerobot_act_converged \\
        --sizes='[{"dim_model": 64, ...}, {}]' --name=stock_sizes_hopper_act

Each size (policy overrides on top of the method's, smallest first; ``{}`` is the method as configured,
e.g. LeRobot's preset) is timed by the sweep's own calibration (``fast_train`` on the benchmark's
recorded demonstrations, one thread, its first step left out), so the seconds per step are those of the
sweep's runs. A size fits when its converged run's step cap takes at most ``max_hours``: the largest size
that fits is the one a "converged" anchor trains; where none fits, the smallest (the sizes are listed
smallest first, so it is the nearest to fitting). Writes ``<name>.md`` / ``<name>.json`` to ``--out``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd

from lerobot_primenet.bench.config import SweepConfig
from lerobot_primenet.bench.run import prepare_dataset, time_steps
from lerobot_primenet.common.provenance import provenance, write_named_result
from lerobot_primenet.common.tables import markdown_lines


@dataclass
class StockSizesArgs:
    """Seconds per step of a stock policy at several sizes, and which of them fit a convergence run."""

    config: str = "configs/stock_anchors.json"  # the sweep whose benchmark, batch and method are timed
    benchmark: str = "hopper_noisy_velocity"  # a benchmark of that sweep
    method: str = "lerobot_act_converged"  # a method of that sweep (its policy type and observation)
    # policy overrides applied on top of the method's, smallest size first ({} = the method as it is)
    sizes: list[dict] = field(default_factory=lambda: [{}])
    steps: int = 8  # timed steps per size (the first is left out)
    # step cap of a converged run (default: the method's early_stopping max_steps)
    cap_steps: int | None = None
    max_hours: float = 2.5  # a size fits when cap_steps of it take at most this long (the anchors' rule)
    out: str = "eval/results"  # folder of the results
    name: str = "stock_sizes"  # file stem of the results (<name>.md, <name>.json)


def parameters(policy_type: str, overrides: dict, root: Path, repo_id: str) -> int:
    """Parameters of the policy built by LeRobot's factory on the recorded dataset's features."""
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies import make_policy, make_policy_config

    config = make_policy_config(policy_type, device="cpu", push_to_hub=False, **overrides)
    policy = make_policy(config, ds_meta=LeRobotDatasetMetadata(repo_id, root=root))
    return sum(p.numel() for p in policy.parameters())


def main(argv: list[str] | None = None) -> list[dict]:
    args = draccus.parse(StockSizesArgs, args=argv)
    cfg = SweepConfig.load(args.config)
    bench = cfg.benchmark(args.benchmark)
    method = cfg.method(args.method)
    if args.steps < 3:
        raise ValueError(f"--steps must be at least 3 (the first step is left out), got {args.steps}.")
    cap = args.cap_steps or method.max_steps(bench.steps(cfg.steps, cfg.batch_size))
    root = prepare_dataset(cfg, bench, method)
    load = os.getloadavg()[0]  # other processes on the machine slow every size alike
    rows = []
    for size in args.sizes:
        overrides = {**bench.policy_overrides, **method.overrides, **size}
        timing = Path(cfg.out) / f".sizes_{args.name}"
        s_per_step = time_steps(cfg, bench, method, 0, root, overrides, timing, args.steps)
        hours = cap * s_per_step / 3600
        rows.append(
            {
                "size": size,
                "parameters": parameters(method.policy_type, overrides, root, f"local/{root.name}"),
                "s_per_step": s_per_step,
                "hours_at_cap": hours,
                "fits": hours <= args.max_hours,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    fitting = [i for i, row in enumerate(rows) if row["fits"]]
    meta = {
        **provenance("python eval/bench_stock_sizes.py", argv),
        "config": args.config,
        "benchmark": args.benchmark,
        "method": args.method,
        "policy_type": method.policy_type,
        "batch_size": cfg.batch_size,
        "cap_steps": cap,
        "max_hours": args.max_hours,
        "timed_steps": args.steps,
        "load_average": load,
        "cpu_count": os.cpu_count(),
        "largest_fitting": rows[fitting[-1]]["size"] if fitting else None,
        "chosen": rows[fitting[-1] if fitting else 0]["size"],
    }
    shared = {
        k: v
        for k, v in args.sizes[0].items()
        if all(size.get(k, v) == v and k in size for size in args.sizes)
    }
    table = pd.DataFrame(
        [
            [
                json.dumps({k: v for k, v in row["size"].items() if k not in shared})
                if row["size"]
                else "as configured",
                row["parameters"],
                f"{row['s_per_step']:.3f}",
                f"{row['hours_at_cap']:.1f}",
                "yes" if row["fits"] else "no",
            ]
            for row in rows
        ],
        columns=["size (overrides)", "parameters", "s / step", f"h for {cap} steps", "fits"],
    )
    chosen = json.dumps(meta["chosen"]) if meta["chosen"] else "as configured"
    verdict = (
        f"Largest size that fits, the one the converged anchor trains: {chosen}."
        if fitting
        else f"No size fits: the converged anchor trains the smallest, {chosen} "
        f"({rows[0]['hours_at_cap']:.1f} h at the cap)."
    )
    lines = [
        f"Sizes of `{args.method}` ({method.policy_type}) on `{args.benchmark}`: seconds per step at batch "
        f"{cfg.batch_size} (the sweep's calibration, {args.steps} steps, one thread), and whether a converged "
        f"run's cap of {cap} steps takes at most {args.max_hours:g} h. Load average at the start "
        f"{load:.1f} on {os.cpu_count()} cores.",
        "",
        *([f"Every size: {json.dumps(shared)}.", ""] if shared else []),
        *markdown_lines(table),
        "",
        verdict,
    ]
    write_named_result(Path(args.out), args.name, meta, {"rows": rows}, lines)
    return rows


if __name__ == "__main__":
    main()
