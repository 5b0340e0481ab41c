"""Record a demonstration dataset (LeRobotDataset v3) in one of the plugin's env types.

    primenet-record --env.type=mujoco_pomdp --env.task=Hopper-v5 --env.pomdp=noisy_velocity --root=data/hopper
    primenet-record --env.type=urban_driving --env.traffic=mixed --root=data/driving
    primenet-record --config_path=record.json          # the same fields from a file

(``python -m lerobot_primenet.datasets`` is the same command.) Any field of the env type's config is a
flag (``--env.contact_forces=false``, ``--env.image_channels=3``). The demonstrator is the env type's
shipped expert by default (MuJoCo: the task's; driving: the rule-based driver), ``shipped:<name>`` a
shipped expert by name, a path stem an exported expert, ``random`` uniform actions. The size and the DART
noise default to the task's (the paper's dataset sizes on MuJoCo and no noise; driving: 100k frames,
noise bursts on 10% of the steps).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import draccus
from lerobot.envs import EnvConfig

from ..envs import MujocoPOMDPEnv
from ..tasks import get_task
from .recording import expert_actor, record_dataset


@dataclass
class RecordConfig:
    """What to record and where."""

    # the env type and its options (--env.type=mujoco_pomdp|urban_driving|metaworld_small, --env.<field>=...)
    env: EnvConfig = field(default_factory=lambda: MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity"))
    root: str = ""  # new dataset folder (must not exist)
    repo_id: str | None = None  # dataset repo id; None = local/<folder name>
    frames: int | None = None  # transitions; None = the task's default size
    expert: str = "shipped"  # shipped, shipped:<name>, an exported expert's path stem, or random
    dart_noise_std: float | None = None  # std of the noise on executed actions; None = the task's
    dart_noise_fraction: float | None = None  # share of noisy steps, in bursts; None = the task's
    video: bool = False  # store frames as video (default: PNG images)
    seed: int = 0


def record(cfg: RecordConfig):
    """Record ``cfg``'s dataset; returns it."""
    if not cfg.root:
        raise ValueError("--root is required: the new dataset folder.")
    task = get_task(cfg.env)
    actor = None if cfg.expert == "random" else expert_actor(task.expert(cfg.env, cfg.expert))
    std, fraction = task.demonstration_noise(cfg.env)
    root = Path(cfg.root)
    return record_dataset(
        cfg.env,
        actor,
        cfg.repo_id or f"local/{root.name}",
        root,
        cfg.frames or task.default_frames(cfg.env),
        cfg.seed,
        actor_name=cfg.expert if cfg.expert == "random" else f"expert:{cfg.expert}",
        action_noise_std=std if cfg.dart_noise_std is None else cfg.dart_noise_std,
        action_noise_fraction=fraction if cfg.dart_noise_fraction is None else cfg.dart_noise_fraction,
        use_videos=cfg.video,
    )


def main(argv: list[str] | None = None) -> None:
    cfg = draccus.parse(RecordConfig, args=argv)
    dataset = record(cfg)
    print(
        f"recorded {dataset.num_frames} frames in {dataset.num_episodes} episodes to {cfg.root} ({cfg.expert})"
    )


if __name__ == "__main__":
    main()
