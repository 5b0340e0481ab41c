"""Samples/s of the fast training path vs `lerobot-train`, same policy, data and flags, one run.

    python eval/bench_fast_path.py [--policy=primenet] [--batch_size=64] [--num_workers=2]

Each trainer runs twice, for ``--short`` and a long number of steps (``--long`` for lerobot-train,
``--fast_long`` for the fast path, which needs many more to rise above start-up noise); the difference of
the wall times cancels start-up (imports, dataset loading): samples/s = (long - short) * batch / (t_long - t_short).
Writes ``fast_path_speed.md/.json`` to ``--out`` (default ``eval/results``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import draccus
import pandas as pd

from lerobot_primenet.common.provenance import provenance
from lerobot_primenet.common.tables import markdown_lines

BIN = Path(sys.executable).parent


@dataclass
class FastPathArgs:
    """Training samples/s of the fast path (lerobot_primenet.fast_train) vs `lerobot-train`, same flags."""

    policy: str = "primenet"  # --policy.type of both trainers
    batch_size: int = 64  # samples per optimisation step
    num_workers: int = 2  # lerobot-train data loader workers
    short: int = 50  # short run of both trainers (its wall time is subtracted)
    long: int = 300  # long run of lerobot-train
    fast_long: int = 5000  # long run of the fast path (it is much faster)
    frames: int = 5000  # recorded Hopper frames both train on
    # OMP_NUM_THREADS for both trainers (the sweep trains with 1); default: torch's own choice
    torch_threads: int | None = None
    out: str = "eval/results"  # folder of fast_path_speed.md/.json


def timed(cmd: list[str], env: dict) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(FastPathArgs, args=argv)

    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    work = Path(tempfile.mkdtemp())
    record_dataset(
        MujocoPOMDPEnv(task="Hopper-v5"), None, "local/fast", work / "dataset", args.frames, seed=0
    )
    common = [
        f"--policy.type={args.policy}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--dataset.repo_id=local/fast",
        f"--dataset.root={work / 'dataset'}",
        "--dataset.use_imagenet_stats=false",
        f"--batch_size={args.batch_size}",
        "--save_checkpoint=false",
        "--log_freq=1000",
        "--wandb.enable=false",
        "--seed=0",
    ]
    trainers = {
        "lerobot-train": [
            str(BIN / "lerobot-train"),
            *common,
            f"--num_workers={args.num_workers}",
            "--env_eval_freq=0",
        ],
        "fast_train": [sys.executable, "-m", "lerobot_primenet.fast_train", *common],
    }
    env = dict(os.environ)
    if args.torch_threads is not None:
        env["OMP_NUM_THREADS"] = str(args.torch_threads)
    threads = (
        "torch's default threads" if args.torch_threads is None else f"{args.torch_threads} torch thread(s)"
    )
    rows = {}
    for name, cmd in trainers.items():
        long = args.fast_long if name == "fast_train" else args.long
        times = {
            steps: timed([*cmd, f"--steps={steps}", f"--output_dir={work / f'{name}_{steps}'}"], env)
            for steps in (args.short, long)
        }
        seconds = times[long] - times[args.short]
        rows[name] = {"wall_s": times, "samples_per_s": (long - args.short) * args.batch_size / seconds}
    ratio = rows["fast_train"]["samples_per_s"] / rows["lerobot-train"]["samples_per_s"]
    meta = provenance("python eval/bench_fast_path.py", argv)
    commit, command = meta["commit"], meta["command"]
    table = (
        "\n".join(
            [
                f"Training throughput, {args.policy} on {args.frames} Hopper frames, batch {args.batch_size} "
                f"(lerobot-train with {args.num_workers} loader workers; {threads}), one run",
                "",
                *markdown_lines(
                    pd.DataFrame(
                        [[name, f"{row['samples_per_s']:.0f}"] for name, row in rows.items()],
                        columns=["trainer", "samples/s"],
                    )
                ),
                "",
                f"fast path / lerobot-train = **{ratio:.1f}x**",
                "",
                f"`{command}` at commit {commit}, {time.strftime('%Y-%m-%d')}",
            ]
        )
        + "\n"
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "fast_path_speed.md").write_text(table)
    (out / "fast_path_speed.json").write_text(
        json.dumps(
            {
                "command": command,
                "commit": commit,
                "date": time.strftime("%Y-%m-%d"),
                "ratio": ratio,
                "rows": rows,
            },
            indent=2,
        )
    )
    print(table)


if __name__ == "__main__":
    main()
