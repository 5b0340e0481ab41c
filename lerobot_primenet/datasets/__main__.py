"""Record a demonstration dataset (LeRobotDataset v3) in the mujoco_pomdp env type.

    python -m lerobot_primenet.datasets --task Hopper-v5 --pomdp noisy_velocity --frames 20000 --root data/hopper

The demonstrator is the expert shipped for the task (``--expert shipped``, the default when one
exists), an exported expert (``--expert path/to/stem``) or ``--expert random``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..envs import POMDP_MODES, MujocoPOMDPEnv
from ..experts.expert import Expert, list_shipped
from .recording import expert_actor, record_dataset

PAPER_SIZES = {"Hopper-v5": 20_000, "HalfCheetah-v5": 10_000, "Ant-v5": 10_000}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="Hopper-v5", help="gymnasium MuJoCo task")
    parser.add_argument("--pomdp", default="noisy_velocity", choices=POMDP_MODES)
    parser.add_argument("--velocity-noise-std", type=float, default=0.2)
    parser.add_argument("--frames", type=int, default=None, help="transitions (default: the paper's size)")
    parser.add_argument(
        "--expert", default=None, help="'shipped' (default if available), a path stem, or 'random'"
    )
    parser.add_argument("--dart-noise-std", type=float, default=0.0, help="noise on executed actions (DART)")
    parser.add_argument("--root", type=Path, required=True, help="new dataset folder (must not exist)")
    parser.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<folder name>)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    choice = args.expert or ("shipped" if args.task in list_shipped() else "random")
    if choice == "random":
        actor, name = None, "random"
    else:
        expert = Expert.shipped(args.task) if choice == "shipped" else Expert.load(choice)
        if expert.env_id != args.task:
            parser.error(f"the expert was trained on {expert.env_id}, not {args.task}")
        actor, name = expert_actor(expert), f"expert:{choice}"
    env_cfg = MujocoPOMDPEnv(task=args.task, pomdp=args.pomdp, velocity_noise_std=args.velocity_noise_std)
    frames = args.frames or PAPER_SIZES.get(args.task, 10_000)
    dataset = record_dataset(
        env_cfg,
        actor,
        args.repo_id or f"local/{args.root.name}",
        args.root,
        frames,
        args.seed,
        actor_name=name,
        action_noise_std=args.dart_noise_std,
    )
    print(f"recorded {dataset.num_frames} frames in {dataset.num_episodes} episodes to {args.root} ({name})")


if __name__ == "__main__":
    main()
