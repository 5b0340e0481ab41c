"""Record a demonstration dataset: ``python -m lerobot_primenet.datasets --task Hopper-v5 --root data/hopper``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..envs import POMDP_MODES, MujocoPOMDPEnv
from .recording import record_dataset


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="Hopper-v5", help="gymnasium MuJoCo task")
    parser.add_argument("--pomdp", default="noisy_velocity", choices=POMDP_MODES)
    parser.add_argument("--velocity-noise-std", type=float, default=0.2)
    parser.add_argument("--frames", type=int, default=20_000, help="transitions to record")
    parser.add_argument("--root", type=Path, required=True, help="new dataset folder (must not exist)")
    parser.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<folder name>)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    env_cfg = MujocoPOMDPEnv(task=args.task, pomdp=args.pomdp, velocity_noise_std=args.velocity_noise_std)
    dataset = record_dataset(env_cfg, None, args.repo_id or f"local/{args.root.name}", args.root, args.frames, args.seed)
    print(f"recorded {dataset.num_frames} frames in {dataset.num_episodes} episodes to {args.root}")


if __name__ == "__main__":
    main()
