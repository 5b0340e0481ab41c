"""The README's demo: record demonstrations, train PrimeNet with `lerobot-train`, evaluate it with
`lerobot-eval`, print a results table. Everything offline, on data this script makes.

    python eval/demo.py [--task Hopper-v5] [--pomdp noisy_velocity] [--steps 300]

The demonstrator is a uniform-random policy (the experts arrive with their own issue), so the numbers
show that the pipeline runs end to end, not what PrimeNet can reach.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def run(cmd: list[str]) -> float:
    """Run a CLI command, stream its output to a log next to the run, return its wall time."""
    start = time.time()
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    return time.time() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="Hopper-v5")
    parser.add_argument(
        "--pomdp", default="noisy_velocity", choices=["noisy_velocity", "positions_only", "full"]
    )
    parser.add_argument("--frames", type=int, default=2000, help="demonstration transitions to record")
    parser.add_argument("--steps", type=int, default=300, help="lerobot-train optimisation steps")
    parser.add_argument("--episodes", type=int, default=4, help="lerobot-eval episodes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/demo") / time.strftime("%Y%m%d-%H%M%S"))
    args = parser.parse_args()

    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    env_cfg = MujocoPOMDPEnv(task=args.task, pomdp=args.pomdp)
    dataset_root = args.out / "dataset"
    repo_id = f"local/{args.task.lower()}_{args.pomdp}_random"
    start = time.time()
    record_dataset(env_cfg, None, repo_id, dataset_root, args.frames, seed=args.seed)
    record_s = time.time() - start

    env_args = [
        "--env.type=mujoco_pomdp",
        f"--env.task={args.task}",
        f"--env.pomdp={args.pomdp}",
        "--env.render_every=25",
        f"--eval.n_episodes={args.episodes}",
        f"--eval.batch_size={min(args.episodes, 4)}",
    ]
    train_s = run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=primenet",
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
            f"--output_dir={args.out / 'train'}",
        ]
    )
    eval_s = run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={args.out / 'train/checkpoints/last/pretrained_model'}",
            "--policy.device=cpu",
            *env_args,
            f"--seed={args.seed}",
            f"--output_dir={args.out / 'eval'}",
        ]
    )
    overall = json.loads((args.out / "eval/eval_info.json").read_text())["overall"]
    rows = [
        ("task", f"{args.task} ({args.pomdp})"),
        ("demonstrations", f"{args.frames} transitions, random policy ({record_s:.0f} s to record)"),
        ("lerobot-train primenet", f"{args.steps} steps, batch 64 ({train_s:.0f} s)"),
        ("lerobot-eval", f"{overall['n_episodes']} episodes ({eval_s:.0f} s)"),
        ("avg return", f"{overall['avg_sum_reward']:.1f}"),
        ("success (no fall) %", f"{overall['pc_success']:.0f}"),
        ("outputs", str(args.out)),
    ]
    width = max(len(k) for k, _ in rows)
    print("\n| " + "what".ljust(width) + " | result |\n|" + "-" * (width + 2) + "|--------|")
    for key, value in rows:
        print(f"| {key.ljust(width)} | {value} |")


if __name__ == "__main__":
    main()
