"""The urban driving env and its privileged expert, measured: success per traffic level over seeded
routes, with and without DART noise, and env steps/s with the observation frame rendered.

    python eval/driving_expert.py                     # 100 routes per level and noise setting
    python eval/driving_expert.py --episodes=10       # quicker

Writes eval/results/driving_expert/{table.md,results.json}. Routes use seeds 10_000 + i (the
recorder uses seeds from 0), so these are held-out routes.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
from tqdm import tqdm

from lerobot_primenet.common.provenance import provenance, write_result
from lerobot_primenet.common.tables import markdown_lines
from lerobot_primenet.datasets.recording import DARTNoise
from lerobot_primenet.envs.configuration_urban_driving import DRIVING_DART_NOISE as DEFAULT_NOISE
from lerobot_primenet.envs.urban_driving import TRAFFIC_LEVELS, make_urban_driving_env
from lerobot_primenet.experts.driving import DrivingExpert

ROOT = Path(__file__).resolve().parents[1]
LIGHT_MODES = ("approach", "fixed_cycle")


@dataclass
class DrivingExpertArgs:
    """Success of the privileged driving expert per traffic level, with and without DART noise."""

    episodes: int = 100  # held-out routes per traffic level and noise setting
    light_mode: str = "approach"  # traffic lights: approach or fixed_cycle
    noise_std: float = DEFAULT_NOISE["std"]  # std of the DART noise bursts (noisy rows)
    noise_fraction: float = DEFAULT_NOISE["fraction"]  # fraction of steps in a DART burst (noisy rows)
    signals: str = "bars"  # how lights are drawn in the observed frame: bars or heads
    view: str = "top"  # the observed frame: top (from above) or forward (a camera looking down the road)
    frame_height: int = 64  # [px] of the observed frame
    frame_width: int = 128  # [px] of the observed frame
    out: str = str(ROOT / "eval/results/driving_expert")  # folder of table.md and results.json


def run_level(
    traffic: str, light_mode: str, episodes: int, noise: DARTNoise | None, seed: int, frame: dict
) -> dict:
    """The expert's routes at one traffic level; ``frame``: the observation's options (signals, height)."""
    env = make_urban_driving_env(traffic=traffic, light_mode=light_mode, render_mode=None, **frame)
    expert, rng = DrivingExpert(), np.random.default_rng(seed)
    outcomes, stops, violations, progress, steps, env_time = Counter(), [], 0, [], 0, 0.0
    for i in tqdm(range(episodes), desc=f"{traffic} {'noisy' if noise else 'clean'}", leave=False):
        obs, info = env.reset(seed=10_000 + i)
        if noise:
            noise.reset()
        done = False
        while not done:
            action = expert(info["true_observation"])
            if noise:
                action = np.clip(noise(action, rng), -1, 1)
            start = time.process_time()
            obs, _, terminated, truncated, info = env.step(action)
            env_time += time.process_time() - start
            steps += 1
            done = terminated or truncated
        outcomes[info["outcome"]] += 1
        stops.append(info["stops"])
        violations += info["red_light_violations"]
        progress.append(info["progress"])
    env.close()
    return {
        "episodes": episodes,
        "success_pct": 100.0 * outcomes["success"] / episodes,
        "outcomes": dict(outcomes),
        "stops_per_route": float(np.mean(stops)),
        "red_light_violations": violations,
        "progress_pct": float(np.mean(progress)),
        "steps_per_route": steps / episodes,
        "env_steps_per_s": steps / env_time,
    }


EXPERT_COLUMNS = [
    "traffic",
    "noise",
    "success %",
    "outcomes",
    "stops / route",
    "red-light violations",
    "progress %",
    "steps / route",
    "env steps/s",
]


def table_row(key: str, r: dict) -> list:
    """One row of the expert's table: a (traffic, noise) setting's ``run_level`` summary."""
    traffic, noise = key.split("/")
    return [
        traffic,
        noise,
        f"{r['success_pct']:.0f}",
        ", ".join(f"{k} {v}" for k, v in sorted(r["outcomes"].items())),
        f"{r['stops_per_route']:.2f}",
        str(r["red_light_violations"]),
        f"{r['progress_pct']:.1f}",
        f"{r['steps_per_route']:.0f}",
        f"{r['env_steps_per_s']:.0f}",
    ]


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(DrivingExpertArgs, args=argv)
    if args.light_mode not in LIGHT_MODES:
        raise ValueError(f"--light_mode={args.light_mode!r} is not one of {', '.join(LIGHT_MODES)}")
    out = Path(args.out)
    prov = provenance("python eval/driving_expert.py", argv)  # the commit the run starts from
    rows = {}
    for traffic in TRAFFIC_LEVELS:
        for noisy in (False, True):
            noise = DARTNoise(args.noise_std, args.noise_fraction) if noisy else None
            rows[f"{traffic}/{'noisy' if noisy else 'clean'}"] = run_level(
                traffic,
                args.light_mode,
                args.episodes,
                noise,
                seed=0,
                frame={
                    "signals": args.signals,
                    "view": args.view,
                    "frame_height": args.frame_height,
                    "frame_width": args.frame_width,
                },
            )
    lines = [
        f"Privileged expert on the urban corridor ({args.light_mode} lights, signals drawn as {args.signals}), "
        f"{args.episodes} held-out routes "
        f"per row; noisy = DART bursts on {args.noise_fraction:.0%} of steps, std {args.noise_std}.",
        "",
        *markdown_lines(pd.DataFrame([table_row(key, r) for key, r in rows.items()], columns=EXPERT_COLUMNS)),
    ]
    lines += [
        "",
        f"env steps/s: CPU seconds of this process inside env.step (3 simulation steps + the "
        f"{args.frame_height}x{args.frame_width} {args.view}-view observation frame), one core; other jobs",
        "on the machine do not count against it.",
        "",
        f"Command: `{prov['command']}`, commit {prov['commit']}, {prov['date']}.",
    ]
    result = {
        "rows": rows,
        "light_mode": args.light_mode,
        "noise": asdict(args) | {"out": str(out)},
        **prov,
    }
    write_result(out, result, lines)
    return result


if __name__ == "__main__":
    main()
