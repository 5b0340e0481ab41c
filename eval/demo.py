"""The README's demo: record demonstrations, train PrimeNet and two baselines with `lerobot-train`,
evaluate each with `lerobot-eval`, print a results table. Everything offline, on data this script makes.

    python eval/demo.py [--task=HalfCheetah-v5] [--pomdp=positions_only] [--steps=300]

The demonstrator is the task's shipped expert when there is one (the default task is the first of
Hopper, HalfCheetah, Ant with a shipped expert), otherwise a uniform-random policy -- then the numbers
only show that the pipeline runs end to end. Same data, steps, batch size, seed and evaluation episodes
for every method; a few hundred steps is far too short for the methods to separate: the benchmark
sweeps (`make bench-small`, `make bench`) are the comparison.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd

from lerobot_primenet.common.tables import markdown_lines

BIN = Path(sys.executable).parent
METHODS = [
    ("PrimeNet", ["--policy.type=primenet"]),
    ("vanilla BC (history)", ["--policy.type=bc"]),
    ("key-input-only BC", ["--policy.type=bc", "--policy.observation_input=key"]),
]
POMDPS = ("noisy_velocity", "positions_only", "full")


@dataclass
class DemoArgs:
    """Record demonstrations, train PrimeNet and two baselines with lerobot-train, evaluate each."""

    # MuJoCo task; default: the first of Hopper, HalfCheetah, Ant with a shipped expert
    task: str | None = None
    pomdp: str = "positions_only"  # observation setting: noisy_velocity, positions_only or full
    frames: int = 5000  # demonstration transitions to record
    steps: int = 300  # lerobot-train optimisation steps per method
    episodes: int = 4  # lerobot-eval episodes per method
    seed: int = 0  # seed of the recording, the training and the evaluation
    # folder of the dataset, the checkpoints and the logs; default: outputs/demo/<date-time>
    out: str = field(default_factory=lambda: str(Path("outputs/demo") / time.strftime("%Y%m%d-%H%M%S")))


def run(cmd: list[str], log: Path) -> float:
    """Run a CLI command with its output in ``log``; return its wall time."""
    start = time.time()
    print("$", " ".join(cmd), flush=True)
    with open(log, "w") as handle:
        result = subprocess.run(cmd, stdout=handle, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        sys.exit(f"command failed (exit {result.returncode}); see {log}")
    return time.time() - start


def default_task() -> str:
    from lerobot_primenet.experts.expert import list_shipped

    shipped = list_shipped()
    return next((t for t in ("Hopper-v5", "HalfCheetah-v5", "Ant-v5") if t in shipped), "Hopper-v5")


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(DemoArgs, args=argv)
    if args.pomdp not in POMDPS:
        raise ValueError(f"--pomdp={args.pomdp!r} is not one of {', '.join(POMDPS)}")
    out = Path(args.out)

    from lerobot_primenet.datasets import expert_actor, record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv
    from lerobot_primenet.experts.expert import Expert, list_shipped

    task = args.task or default_task()
    expert = Expert.shipped(task) if task in list_shipped() else None
    demonstrator = f"shipped {expert.card['algo']} expert" if expert else "random policy"
    env_cfg = MujocoPOMDPEnv(task=task, pomdp=args.pomdp)
    dataset_root = out / "dataset"
    repo_id = f"local/{task.lower()}_{args.pomdp}"
    start = time.time()
    record_dataset(
        env_cfg,
        expert_actor(expert) if expert else None,
        repo_id,
        dataset_root,
        args.frames,
        seed=args.seed,
        actor_name=demonstrator,
    )
    record_s = time.time() - start

    env_args = [
        "--env.type=mujoco_pomdp",
        f"--env.task={task}",
        f"--env.pomdp={args.pomdp}",
        f"--eval.n_episodes={args.episodes}",
        f"--eval.batch_size={min(args.episodes, 4)}",
    ]
    rows = []
    for index, (name, policy_args) in enumerate(METHODS):
        run_dir = out / f"method{index}"
        run_dir.mkdir(parents=True)
        train_s = run(
            [
                str(BIN / "lerobot-train"),
                *policy_args,
                "--policy.device=cpu",
                "--policy.push_to_hub=false",
                f"--dataset.repo_id={repo_id}",
                f"--dataset.root={dataset_root}",
                "--dataset.use_imagenet_stats=false",
                f"--steps={args.steps}",
                "--batch_size=64",
                f"--save_freq={args.steps}",
                "--log_freq=100",
                "--env_eval_freq=0",
                "--num_workers=0",
                f"--seed={args.seed}",
                "--wandb.enable=false",
                f"--output_dir={run_dir / 'train'}",
            ],
            run_dir / "train.log",
        )
        eval_s = run(
            [
                str(BIN / "lerobot-eval"),
                f"--policy.path={run_dir / 'train/checkpoints/last/pretrained_model'}",
                "--policy.device=cpu",
                *env_args,
                f"--seed={args.seed}",
                f"--output_dir={run_dir / 'eval'}",
            ],
            run_dir / "eval.log",
        )
        overall = json.loads((run_dir / "eval/eval_info.json").read_text())["overall"]
        rows.append((name, overall["avg_sum_reward"], overall["pc_success"], train_s, eval_s))

    reference = f", expert return {expert.card['eval_return_mean']:.0f}" if expert else ""
    print(
        f"\n{task} ({args.pomdp}); {args.frames} demonstration transitions from a {demonstrator}{reference} "
        f"(recorded in {record_s:.0f} s); {args.steps} lerobot-train steps, batch 64, seed {args.seed}; "
        f"{args.episodes} lerobot-eval episodes\n"
    )
    cells = [
        [name, f"{avg_return:.1f}", f"{success:.0f}", f"{train_s:.0f}", f"{eval_s:.0f}"]
        for name, avg_return, success, train_s, eval_s in rows
    ]
    columns = ["method", "avg return", "success %", "train wall s", "eval wall s"]
    print("\n".join(markdown_lines(pd.DataFrame(cells, columns=columns))))
    print(f"\noutputs: {out}")


if __name__ == "__main__":
    main()
