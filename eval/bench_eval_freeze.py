"""What freezing finished sub-envs changes in an evaluation: its cost, and (only) the returns.

    python eval/bench_eval_freeze.py --config=configs/driving_regime.json --benchmark=driving_forward_small \\
        --method=vanilla_bc --seed=0 --suite=dense --episodes=20

Evaluates one committed sweep run's checkpoint on the same seeded episodes twice, on one torch thread:
with the plugin's vector envs (a finished sub-env replays its end, :mod:`lerobot_primenet.envs.vector_envs`)
and with LeRobot's base ``EnvConfig.create_envs`` (a finished sub-env autoresets and keeps simulating until
the batch's last episode ends). Reports the CPU seconds of each, their ratio, whether success and the env
type's episode metrics agree, and how far apart the per-episode returns are. Writes
``eval_freeze_<benchmark>.md/.json`` to ``--out``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
import torch
from lerobot.envs import EnvConfig

from lerobot_primenet.bench.config import TRAINED_FILE, SweepConfig, run_dir, trained_checkpoint
from lerobot_primenet.bench.evaluate import evaluate_suites
from lerobot_primenet.common.provenance import provenance
from lerobot_primenet.common.tables import markdown_lines
from lerobot_primenet.envs.vector_envs import FrozenFinishedEpisodes

UNCOMPARED = {"avg_return", "episode_returns", "eval_s"}


@dataclass
class FreezeArgs:
    """One sweep run's checkpoint, evaluated with and without frozen finished sub-envs."""

    config: str = "configs/driving_regime.json"  # the sweep whose run is evaluated
    benchmark: str = "driving_forward_small"
    method: str = "vanilla_bc"
    seed: int = 0  # the run's seed; its evaluation seeds are the sweep's (100000 + 1000 * seed + i)
    suite: str = "dense"  # an evaluation suite of the env type ("" where it has one)
    episodes: int = 20
    batch_size: int = 10  # envs stepped side by side, as in the sweeps
    out: str = "eval/results"  # folder of eval_freeze_<benchmark>.md/.json


def timed_evaluation(
    checkpoint: Path, env_cfg: EnvConfig, args: FreezeArgs, frozen: bool
) -> tuple[dict, float]:
    """The suite's evaluation result and its CPU seconds, with frozen sub-envs or LeRobot's base vector env."""
    plugin_create_envs = FrozenFinishedEpisodes.create_envs
    if not frozen:
        FrozenFinishedEpisodes.create_envs = EnvConfig.create_envs
    try:
        start = time.process_time()
        result = evaluate_suites(
            checkpoint, env_cfg, args.episodes, args.batch_size, 100_000 + 1000 * args.seed, [args.suite]
        )[args.suite]
        return result, time.process_time() - start
    finally:
        FrozenFinishedEpisodes.create_envs = plugin_create_envs


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(FreezeArgs, args=argv)
    torch.set_num_threads(1)  # thread count changes the last envs' returns of a batch; one, as the sweeps
    cfg = SweepConfig.load(args.config)
    bench, method = cfg.benchmark(args.benchmark), cfg.method(args.method)
    run = run_dir(cfg, args.benchmark, args.method, args.seed)
    if not (run / TRAINED_FILE).exists():
        raise FileNotFoundError(
            f"{run / TRAINED_FILE} does not exist: evaluate a finished run of {args.config}."
        )
    checkpoint = trained_checkpoint(run)
    env_cfg = bench.evaluation_env_config(method)
    frozen, frozen_s = timed_evaluation(checkpoint, env_cfg, args, frozen=True)
    base, base_s = timed_evaluation(checkpoint, env_cfg, args, frozen=False)
    gaps = np.abs(np.subtract(frozen["episode_returns"], base["episode_returns"]))
    same_metrics = all(frozen[k] == base[k] for k in frozen if k not in UNCOMPARED)
    record = {
        **provenance("python eval/bench_eval_freeze.py", argv),
        "run": f"{args.config}: {args.benchmark}/{args.method}/seed{args.seed}",
        "suite": args.suite,
        "episodes": args.episodes,
        "batch_size": args.batch_size,
        "cpu_s": {"frozen": frozen_s, "base": base_s},
        "base_over_frozen": base_s / frozen_s,
        "pc_success": {"frozen": frozen["pc_success"], "base": base["pc_success"]},
        "episode_metrics_identical": same_metrics,
        "episodes_with_other_returns": int((gaps > 0).sum()),
        "max_return_gap": float(gaps.max()),
        "avg_return": {"frozen": frozen["avg_return"], "base": base["avg_return"]},
    }
    rows = [
        [name, f"{record['cpu_s'][key]:.1f}", record["pc_success"][key], f"{record['avg_return'][key]:.4f}"]
        for name, key in [("frozen (the plugin's)", "frozen"), ("LeRobot's base", "base")]
    ]
    columns = ["finished sub-envs", "CPU s", "success %", "avg return"]
    suite = f" ({args.suite})" if args.suite else ""
    lines = [
        f"{record['run']}{suite}, {args.episodes} episodes, batch {args.batch_size}, one thread",
        "",
        *markdown_lines(pd.DataFrame(rows, columns=columns).astype(str)),
        "",
        f"Base / frozen CPU time: {record['base_over_frozen']:.2f}x. Success and the env type's episode "
        f"metrics identical: {'yes' if same_metrics else 'NO'}. Returns differ on "
        f"{record['episodes_with_other_returns']} of {args.episodes} episodes, by at most "
        f"{record['max_return_gap']:.4g} (the next episode's first reward, which the base counts).",
    ]
    table = "\n".join(lines) + f"\n\n`{record['command']}` at commit {record['commit']}, {record['date']}\n"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"eval_freeze_{args.benchmark}.md").write_text(table)
    (out / f"eval_freeze_{args.benchmark}.json").write_text(json.dumps(record, indent=2))
    print(table)


if __name__ == "__main__":
    main()
