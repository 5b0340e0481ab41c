"""Record a demonstration dataset (LeRobotDataset v3) in one of the plugin's env types.

    python -m lerobot_primenet.datasets --task Hopper-v5 --pomdp noisy_velocity --frames 20000 --root data/hopper
    python -m lerobot_primenet.datasets --env urban_driving --traffic mixed --frames 100000 --root data/driving

MuJoCo: the demonstrator is the expert shipped for the task (``--expert shipped``, the default when
one exists), an exported expert (``--expert path/to/stem``) or ``--expert random``; no action noise
unless asked. Driving: the privileged rule-based expert (``--expert rule``) with DART noise bursts on
10% of the steps by default (``--dart-noise-std 0`` turns them off).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..envs import POMDP_MODES, MujocoPOMDPEnv, UrbanDrivingEnv
from ..envs.configuration_urban_driving import (
    DRIVING_DART_NOISE,
    IMAGE_CHANNEL_CHOICES,
    LIGHT_MODE_CHOICES,
    TRAFFIC_CHOICES,
)
from ..experts.expert import Expert, list_shipped
from .recording import expert_actor, record_dataset

PAPER_SIZES = {"Hopper-v5": 20_000, "HalfCheetah-v5": 10_000, "Ant-v5": 10_000}
DRIVING_FRAMES = 100_000


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="mujoco_pomdp", choices=["mujoco_pomdp", "urban_driving"])
    parser.add_argument("--task", default="Hopper-v5", help="gymnasium MuJoCo task")
    parser.add_argument("--pomdp", default="noisy_velocity", choices=POMDP_MODES)
    parser.add_argument("--velocity-noise-std", type=float, default=0.2)
    parser.add_argument("--frames", type=int, default=None, help="transitions (default: the paper's size)")
    parser.add_argument(
        "--expert", default=None, help="'shipped' (default if available), a path stem, or 'random'"
    )
    parser.add_argument(
        "--dart-noise-std", type=float, default=None, help="noise on executed actions (DART; driving: 0.4)"
    )
    parser.add_argument(
        "--dart-noise-fraction",
        type=float,
        default=None,
        help="share of noisy steps, in bursts (driving: 0.1)",
    )
    parser.add_argument("--traffic", default="mixed", choices=TRAFFIC_CHOICES, help="driving traffic level")
    parser.add_argument("--light-mode", default="approach", choices=LIGHT_MODE_CHOICES)
    parser.add_argument(
        "--image-channels",
        type=int,
        default=1,
        choices=IMAGE_CHANNEL_CHOICES,
        help="driving: 3 = the grayscale frame in 3 channels (stock policies' torchvision backbones)",
    )
    parser.add_argument(
        "--blank-state",
        action="store_true",
        help="driving: add observation.state = [0.0] (Diffusion and VQ-BeT require a state)",
    )
    parser.add_argument("--video", action="store_true", help="store frames as video (default: PNG images)")
    parser.add_argument("--root", type=Path, required=True, help="new dataset folder (must not exist)")
    parser.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<folder name>)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.env != "urban_driving" and (args.image_channels != 1 or args.blank_state):
        parser.error("--image-channels and --blank-state are options of --env urban_driving")
    if args.env == "urban_driving":
        from ..experts.driving import DrivingExpert

        if args.expert not in (None, "rule"):
            parser.error("the driving env has one expert: --expert rule")
        env_cfg = UrbanDrivingEnv(
            traffic=args.traffic,
            light_mode=args.light_mode,
            image_channels=args.image_channels,
            blank_state=args.blank_state,
        )
        actor, name, frames = expert_actor(DrivingExpert()), "expert:rule", args.frames or DRIVING_FRAMES
        std = DRIVING_DART_NOISE["std"] if args.dart_noise_std is None else args.dart_noise_std
        fraction = (
            DRIVING_DART_NOISE["fraction"] if args.dart_noise_fraction is None else args.dart_noise_fraction
        )
    else:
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
        std, fraction = args.dart_noise_std or 0.0, args.dart_noise_fraction or 1.0
    dataset = record_dataset(
        env_cfg,
        actor,
        args.repo_id or f"local/{args.root.name}",
        args.root,
        frames,
        args.seed,
        actor_name=name,
        action_noise_std=std,
        action_noise_fraction=fraction,
        use_videos=args.video,
    )
    print(f"recorded {dataset.num_frames} frames in {dataset.num_episodes} episodes to {args.root} ({name})")


if __name__ == "__main__":
    main()
