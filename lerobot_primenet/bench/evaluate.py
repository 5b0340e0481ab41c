"""Evaluate a checkpoint over many episodes with vectorised envs, through LeRobot's own ``eval_policy``.

    primenet-evaluate --checkpoint=CKPT --env.type=mujoco_pomdp --env.task=Hopper-v5 --env.pomdp=positions_only
    primenet-evaluate --checkpoint=CKPT --env.type=urban_driving --episodes=100  # NoCrash-style, per traffic level

(``python -m lerobot_primenet.bench.evaluate`` is the same command.) The result is printed per evaluation
suite of the env type (driving: each traffic level; MuJoCo: one, ``""``).

No rendering (``max_episodes_rendered=0``), so this is the fast way to score a policy; ``lerobot-eval``
gives the same numbers with videos.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np
import torch
from lerobot.envs import EnvConfig, make_env_pre_post_processors
from lerobot.scripts.lerobot_eval import eval_policy

from ..diagnostics import load_checkpoint
from ..envs import MujocoPOMDPEnv
from ..tasks import get_task


def single_vector_env(env_cfg: EnvConfig, n_envs: int):
    """The one vector env of ``env_cfg.create_envs`` (``{suite or task group: {task index: env}}``): a
    benchmark evaluates one task, so a config naming several (a MetaWorld group) is an error."""
    envs = [
        vec
        for group in env_cfg.create_envs(n_envs=n_envs, use_async_envs=False).values()
        for vec in group.values()
    ]
    if len(envs) != 1:
        for vec in envs:
            vec.close()
        raise ValueError(
            f"An evaluation runs one task; {env_cfg.type} with these settings builds {len(envs)}."
        )
    return envs[0]


def evaluate_checkpoint(
    checkpoint: str | Path,
    env_cfg: EnvConfig,
    n_episodes: int,
    batch_size: int,
    seed: int,
    loaded=None,
) -> dict:
    """Returns and success rate over ``n_episodes``, with the env type's own metrics (driving: the NoCrash
    route metrics)."""
    policy, preprocessor, postprocessor = loaded or load_checkpoint(checkpoint)
    env = single_vector_env(env_cfg, min(batch_size, n_episodes))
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
        task_metrics = get_task(env_cfg).episode_metrics(env, len(info["per_episode"]))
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
    result.update(task_metrics)
    return result


def evaluate_suites(
    checkpoint: str | Path,
    env_cfg: EnvConfig,
    n_episodes: int,
    batch_size: int,
    seed: int,
    suites: list[str] | None = None,
    overrides: dict | None = None,
) -> dict:
    """:func:`evaluate_checkpoint` in every evaluation suite of the env type's task (driving: each traffic
    level, NoCrash-style, on the same seeded routes), ``suites`` of them if given, keyed by suite name;
    ``overrides``: policy config fields changed at loading (e.g. PrimeNet's ``inference``).

    ``env_cfg`` is first put in the observation layout the policy was trained on (driving: grayscale or
    3-channel frames, a blank state or none, read from its input features)."""
    loaded = load_checkpoint(checkpoint, overrides)
    task = get_task(env_cfg)
    available = task.evaluation_suites(task.for_policy(env_cfg, loaded[0].config))
    unknown = set(suites or []) - set(available)
    if unknown:
        raise ValueError(
            f"Unknown evaluation suite(s) {sorted(unknown)}; {env_cfg.type} has {sorted(available)}."
        )
    return {
        name: evaluate_checkpoint(checkpoint, suite, n_episodes, batch_size, seed, loaded)
        for name, suite in available.items()
        if suites is None or name in suites
    }


def evaluate_point(
    checkpoint: str | Path,
    env_cfg: EnvConfig,
    n_episodes: int,
    batch_size: int,
    seed: int,
    suites: list[str],
    overrides: dict | None = None,
) -> dict:
    """One evaluation of a sweep's run: :func:`evaluate_checkpoint`'s result where the env type has one
    suite; otherwise the mean return and success over ``suites`` with each suite's result under
    ``"levels"`` (driving: the traffic levels)."""
    results = evaluate_suites(checkpoint, env_cfg, n_episodes, batch_size, seed, suites, overrides)
    if len(results) == 1 and "" in results:
        return results[""]
    return {
        "avg_return": float(np.mean([r["avg_return"] for r in results.values()])),
        "pc_success": float(np.mean([r["pc_success"] for r in results.values()])),
        "eval_s": float(sum(r["eval_s"] for r in results.values())),
        "levels": results,
    }


@dataclass
class EvaluateConfig:
    """What to evaluate, in which env, over how many episodes."""

    checkpoint: str = ""  # a pretrained_model folder
    # the env type and its options (--env.type=mujoco_pomdp|urban_driving, --env.<field>=...)
    env: EnvConfig = field(default_factory=lambda: MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity"))
    episodes: int = 50
    batch_size: int = 10  # envs stepped side by side
    seed: int = 100_000  # episode i resets with seed + i


def main(argv: list[str] | None = None) -> None:
    cfg = draccus.parse(EvaluateConfig, args=argv)
    if not cfg.checkpoint:
        raise ValueError("--checkpoint is required: a pretrained_model folder.")
    result = evaluate_suites(cfg.checkpoint, cfg.env, cfg.episodes, cfg.batch_size, cfg.seed)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
