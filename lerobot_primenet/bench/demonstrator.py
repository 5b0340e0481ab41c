"""The demonstrator's own score on a sweep's held-out episodes, for the headroom its imitators leave.

    python -m lerobot_primenet.bench.demonstrator --config=configs/metaworld.json

For every benchmark of the sweep, the expert its demonstrations come from (the env type's privileged
expert, acting on ``info["true_observation"]``) plays the episodes the runs' final evaluations play: in each
evaluation suite, for every sweep seed ``s``, ``eval_episodes`` episodes reset with
:func:`~lerobot_primenet.bench.config.evaluation_seed` ``(s) + i``. So "BC / expert" compares the two on the
same initial states. Writes ``<out>/demonstrator.json`` (success %, mean return and the mean steps of the
successful episodes, per benchmark and suite); the sweep's table reads it. Benchmarks whose expert is a
shipped card with its own held-out return (MuJoCo) need none, but get one the same way if run.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
from tqdm import tqdm

from ..common.provenance import provenance
from ..datasets.recording import expert_actor
from .config import Benchmark, SweepConfig, evaluation_seed

DEMONSTRATOR_FILE = "demonstrator.json"


def play(env, actor, seed: int) -> dict:
    """One episode of ``actor`` from ``env.reset(seed=seed)``: its return, success and length."""
    obs, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        action = np.asarray(actor(obs, info, None), dtype=np.float32)
        if not np.isfinite(action).all():
            raise ValueError(f"The demonstrator produced a non-finite action at step {steps} (seed {seed}).")
        obs, reward, terminated, truncated, info = env.step(action)
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    return {"return": total, "is_success": bool(info.get("is_success", False)), "steps": steps}


def evaluate_demonstrator(bench: Benchmark, seeds: list[int], episodes: int) -> dict:
    """Per evaluation suite of ``bench``: the demonstrator's success %, mean return and steps to success
    over ``episodes`` held-out episodes for each of ``seeds``."""
    task, env_cfg = bench.env_task, bench.env_task.evaluation_env(bench.env_config())
    actor = expert_actor(task.expert(env_cfg, bench.expert_choice))
    suites = task.evaluation_suites(env_cfg)
    out = {}
    for name in bench.suite_names():
        env = task.recording(suites[name]).env  # the env the demonstrations were recorded in
        try:
            starts = [evaluation_seed(s) + i for s in seeds for i in range(episodes)]
            played = [play(env, actor, start) for start in tqdm(starts, desc=f"{bench.name} {name}".strip())]
        finally:
            env.close()
        steps = [p["steps"] for p in played if p["is_success"]]
        out[name] = {
            "n_episodes": len(played),
            "pc_success": 100.0 * float(np.mean([p["is_success"] for p in played])),
            "avg_return": float(np.mean([p["return"] for p in played])),
            "steps_to_success": float(np.mean(steps)) if steps else None,
        }
    return out


def read_demonstrator(out: str | Path) -> dict:
    """``{benchmark: {suite: summary}}`` of a sweep's results folder; empty where none was evaluated."""
    path = Path(out) / DEMONSTRATOR_FILE
    return json.loads(path.read_text())["benchmarks"] if path.exists() else {}


@dataclass
class DemonstratorArgs:
    """Which sweep's demonstrators to evaluate."""

    config: str = ""  # the sweep's configs/<name>.json
    out: str | None = None  # its results folder; None = the config's `out`


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(DemonstratorArgs, args=argv)
    if not args.config:
        raise ValueError("--config is required: the sweep whose demonstrators to evaluate.")
    cfg = SweepConfig.load(args.config)
    out = Path(args.out or cfg.out)
    benchmarks = {
        bench.name: {
            "demonstrator": bench.expert_name if bench.demonstrator == "shipped" else bench.demonstrator,
            "suites": evaluate_demonstrator(bench, cfg.seeds, cfg.eval_episodes),
        }
        for bench in cfg.benchmarks
        if bench.demonstrator != "random"  # nothing to imitate, no headroom to measure
    }
    record = {
        **provenance("python -m lerobot_primenet.bench.demonstrator", argv),
        "seeds": cfg.seeds,
        "episodes_per_seed": cfg.eval_episodes,
        "benchmarks": benchmarks,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / DEMONSTRATOR_FILE).write_text(json.dumps(record, indent=2))
    return record


if __name__ == "__main__":
    main()
