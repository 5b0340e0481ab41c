"""Evaluate a checkpoint over many episodes with vectorised envs, through LeRobot's own ``eval_policy``.

    python -m lerobot_primenet.bench.evaluate CHECKPOINT --task Hopper-v5 --pomdp positions_only --episodes 50
    python -m lerobot_primenet.bench.evaluate CHECKPOINT --driving --episodes 100   # NoCrash-style, per traffic level

No rendering (``max_episodes_rendered=0``), so this is the fast way to score a policy; ``lerobot-eval``
gives the same numbers with videos.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from lerobot.envs import make_env_pre_post_processors
from lerobot.scripts.lerobot_eval import eval_policy
from lerobot.utils.constants import OBS_STATE

from ..diagnostics import load_checkpoint
from ..envs import MujocoPOMDPEnv, UrbanDrivingEnv
from ..envs.configuration_urban_driving import IMAGE_KEY as DRIVING_IMAGE_KEY
from ..envs.configuration_urban_driving import TRAFFIC_LEVELS


def evaluate_checkpoint(
    checkpoint: str | Path,
    env_cfg: MujocoPOMDPEnv | UrbanDrivingEnv,
    n_episodes: int,
    batch_size: int,
    seed: int,
    loaded=None,
) -> dict:
    """Returns and success rate (and, for driving, the NoCrash route metrics) over ``n_episodes``."""
    policy, preprocessor, postprocessor = loaded or load_checkpoint(checkpoint)
    envs = env_cfg.create_envs(n_envs=min(batch_size, n_episodes), use_async_envs=False)
    env = envs[env_cfg.type][0]
    env_preprocessor, env_postprocessor = make_env_pre_post_processors(
        env_cfg=env_cfg, policy_cfg=policy.config
    )
    start = time.perf_counter()
    try:
        with torch.no_grad():
            info = eval_policy(
                env,
                policy,
                env_preprocessor,
                env_postprocessor,
                preprocessor,
                postprocessor,
                n_episodes=n_episodes,
                max_episodes_rendered=0,
                start_seed=seed,
            )
        routes = [r for sub in getattr(env, "envs", []) for r in getattr(sub.unwrapped, "route_log", [])]
    finally:
        env.close()
    returns = [episode["sum_reward"] for episode in info["per_episode"]]
    result = {
        "avg_return": float(info["aggregated"]["avg_sum_reward"]),
        "pc_success": float(info["aggregated"]["pc_success"]),
        "episode_returns": [float(r) for r in returns],
        "n_episodes": len(returns),
        "eval_s": time.perf_counter() - start,
    }
    if isinstance(env_cfg, UrbanDrivingEnv):
        if len(routes) != len(returns):
            raise RuntimeError(f"{len(routes)} route logs for {len(returns)} evaluated episodes.")
        result.update(route_summary(routes))
    return result


def route_summary(routes: list[dict]) -> dict:
    """CARLA NoCrash's metrics over routes: % success / collision / timeout (+ off-road), mean % progress."""
    n = len(routes)
    return {
        "pc_success": 100.0 * sum(r["is_success"] for r in routes) / n,
        "pc_collision": 100.0 * sum(r["collision"] for r in routes) / n,
        "pc_off_road": 100.0 * sum(r["off_road"] for r in routes) / n,
        "pc_timeout": 100.0 * sum(r["timeout"] for r in routes) / n,
        "n_timeout": int(sum(r["timeout"] for r in routes)),
        "progress": float(sum(r["progress"] for r in routes) / n),
        "red_light_violations": int(sum(r["red_light_violations"] for r in routes)),
    }


def evaluate_driving(
    checkpoint: str | Path, n_episodes: int, batch_size: int, seed: int, levels=TRAFFIC_LEVELS, **env_options
) -> dict:
    """NoCrash-style: ``n_episodes`` seeded routes at each traffic level (the same routes for every policy).

    The observation layout (grayscale or 3-channel frames, a blank state or none) is the one the
    policy was trained on, read from its input features unless ``env_options`` name it."""
    loaded = load_checkpoint(checkpoint)
    env_options = {**driving_observation_layout(loaded[0].config), **env_options}
    return {
        level: evaluate_checkpoint(
            checkpoint, UrbanDrivingEnv(traffic=level, **env_options), n_episodes, batch_size, seed, loaded
        )
        for level in levels
    }


def driving_observation_layout(policy_config) -> dict:
    """``UrbanDrivingEnv`` options matching a policy's inputs: ``image_channels`` from its frame's
    shape (C, H, W), ``blank_state`` if it takes ``observation.state``."""
    features = policy_config.input_features
    if DRIVING_IMAGE_KEY not in features:
        raise ValueError(
            f"The policy has no {DRIVING_IMAGE_KEY!r} input (it has {sorted(features)}): not a driving policy."
        )
    return {
        "image_channels": int(features[DRIVING_IMAGE_KEY].shape[0]),
        "blank_state": OBS_STATE in features,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint")
    parser.add_argument("--task", default="Hopper-v5")
    parser.add_argument("--pomdp", default="noisy_velocity")
    parser.add_argument("--episode-length", type=int, default=None)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--batch-size", type=int, default=10)
    parser.add_argument("--seed", type=int, default=100_000)
    parser.add_argument("--driving", action="store_true", help="urban driving, every traffic level")
    args = parser.parse_args(argv)
    if args.driving:
        result = evaluate_driving(args.checkpoint, args.episodes, args.batch_size, args.seed)
        print(json.dumps(result, indent=2))
        return result
    env_cfg = MujocoPOMDPEnv(
        task=args.task, pomdp=args.pomdp, episode_length=args.episode_length, render_every=0
    )
    result = evaluate_checkpoint(args.checkpoint, env_cfg, args.episodes, args.batch_size, args.seed)
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
