"""Training speed of each policy type relative to vanilla BC, measured in one run.

    python eval/bench_train_speed.py [--methods='[primenet, bc]'] [--steps=300] [--batch_size=64]
    python eval/bench_train_speed.py --benchmark=driving --steps=60 --name=train_speed_driving

Every method is built by LeRobot's own factories (``make_policy`` / ``make_pre_post_processors``) on the
same dataset, recorded in the env of a sweep's benchmark piece (``configs/tasks/<benchmark>.json``: its
env options and every-method policy flags, e.g. driving's 7-frame history), and trained with its Adam
preset on the same pre-collated, preprocessed batches, so the numbers compare the methods' optimisation
steps (forward + backward + Adam), not data loading. Methods are timed in interleaved rounds so that
background load hits all of them alike. Writes ``<name>.md`` / ``<name>.json`` to ``--out``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd
import torch
from torch.utils.data import default_collate

from lerobot_primenet.bench.config import TASK_PIECES, Benchmark, compose
from lerobot_primenet.common.provenance import provenance, write_named_result
from lerobot_primenet.common.tables import markdown_lines
from lerobot_primenet.policies import METHODS

PIECES = Path(__file__).resolve().parents[1] / "configs" / TASK_PIECES


@dataclass
class TrainSpeedArgs:
    """Optimisation steps/s of each policy type, relative to the first, on the same preprocessed batches."""

    # policy types; the first is the reference (default: bc, then every other registered method)
    methods: list[str] | None = None
    steps: int = 300  # timed steps per method
    rounds: int = 5  # interleaved timing rounds
    batch_size: int = 64  # samples per optimisation step
    # the sweep benchmark piece (configs/tasks/<name>.json) whose env and policy flags the methods train with
    benchmark: str = "hopper_noisy_velocity"
    frames: int = 2000  # transitions recorded (by a random actor: the timing does not depend on them)
    n_obs_steps: int | None = None  # history length (default: the benchmark's flag, else the policy's own)
    # extra fields of the env's config, e.g. driving's {"view": "forward", "frame_height": 32, "frame_width": 64}
    env_options: dict = field(default_factory=dict)
    # extra policy-config fields for every method, e.g. {"image_encoder_channels": [32, 64]}
    policy_options: dict = field(default_factory=dict)
    threads: int = 1  # torch threads
    out: str = "eval/results"  # folder of the results
    name: str = "train_speed"  # file stem of the results (<name>.md, <name>.json)


def build(policy_type: str, dataset, overrides: dict):
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    config = make_policy_config(policy_type, device="cpu", push_to_hub=False, **overrides)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    return policy, preprocessor, optimizer


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(TrainSpeedArgs, args=argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.datasets import record_dataset

    piece = compose(args.benchmark, PIECES)
    bench = Benchmark(**{**piece, "env_options": {**piece.get("env_options", {}), **args.env_options}})
    env_cfg = bench.env_task.demonstration_env(bench.env_config())
    overrides = {**bench.policy_overrides, **args.policy_options}
    if args.n_obs_steps:
        overrides["n_obs_steps"] = args.n_obs_steps
    root = Path(tempfile.mkdtemp()) / "dataset"
    recorded = record_dataset(env_cfg, None, "local/speed", root, args.frames, seed=0)
    runs = {}
    methods = args.methods or ["bc", *(name for name in METHODS if name != "bc")]
    for method in methods:
        policy, preprocessor, optimizer = build(method, recorded, overrides)
        deltas = {
            k: [i / recorded.fps for i in policy.config.observation_delta_indices]
            for k in recorded.meta.features
            if k.startswith("observation.")
        }
        if policy.config.action_delta_indices is not None:
            deltas["action"] = [i / recorded.fps for i in policy.config.action_delta_indices]
        data = LeRobotDataset("local/speed", root=root, delta_timestamps=deltas)
        generator = torch.Generator().manual_seed(0)
        batches = [
            preprocessor(
                default_collate(
                    [data[int(i)] for i in torch.randint(len(data), (args.batch_size,), generator=generator)]
                )
            )
            for _ in range(8)
        ]
        runs[method] = {"policy": policy, "optimizer": optimizer, "batches": batches, "seconds": 0.0}

    def step(run, i):
        loss, _ = run["policy"].forward(run["batches"][i % len(run["batches"])])
        run["optimizer"].zero_grad()
        loss.backward()
        run["optimizer"].step()

    for run in runs.values():  # warm-up
        run["policy"].train()
        for i in range(10):
            step(run, i)
    per_round = max(1, args.steps // args.rounds)
    for _ in range(args.rounds):
        for run in runs.values():
            start = time.perf_counter()
            for i in range(per_round):
                step(run, i)
            run["seconds"] += time.perf_counter() - start
    total_steps = per_round * args.rounds
    shutil.rmtree(root.parent, ignore_errors=True)
    base = methods[0]
    results = {
        m: {
            "steps_per_s": total_steps / r["seconds"],
            "relative_to_" + base: (total_steps / r["seconds"]) / (total_steps / runs[base]["seconds"]),
            "parameters": sum(p.numel() for p in r["policy"].parameters()),
        }
        for m, r in runs.items()
    }
    meta = {
        **provenance("python eval/bench_train_speed.py", argv),
        "benchmark": args.benchmark,
        "task": recorded.meta.tasks.index[0],
        "overrides": overrides,
        "batch_size": args.batch_size,
        "timed_steps_per_method": total_steps,
        "torch_threads": args.threads,
    }
    lines = [
        f"Training speed on benchmark `{args.benchmark}`, {meta['task']} (batch {args.batch_size}, {total_steps} optimisation steps each, "
        f"{args.threads} thread, interleaved rounds, one run)",
        "",
    ]
    if args.env_options:
        lines[-1:] = [f"Env options: {json.dumps(args.env_options)}.", ""]
    if args.policy_options:
        lines[-1:] = [f"Policy options for every method: {json.dumps(args.policy_options)}.", ""]
    rows = [
        [m, f"{r['steps_per_s']:.0f}", f"{r['relative_to_' + base]:.2f}", r["parameters"]]
        for m, r in results.items()
    ]
    lines += markdown_lines(
        pd.DataFrame(rows, columns=["method", "steps/s", f"relative to {base}", "parameters"])
    )
    write_named_result(Path(args.out), args.name, meta, {"results": results}, lines)
    return results


if __name__ == "__main__":
    main()
