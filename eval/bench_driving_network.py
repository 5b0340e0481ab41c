"""What the urban corridor's own lanes and closest-lane search save: env steps on highway-env's straight road
network against :func:`lerobot_primenet.envs.urban_corridor.corridor_network`.

    python eval/bench_driving_network.py --routes=3

Per traffic level, two envs of the benchmark's view (forward camera, signal heads, 32x64 frames) take the
same seeded routes driven by the privileged expert, one step each in turn (so background load hits both
alike), on one thread. Reports the milliseconds per env step of each, their ratio, and whether every frame,
reward and route outcome agreed. Writes ``driving_network.md/.json`` to ``--out``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import draccus
import numpy as np
import pandas as pd

from lerobot_primenet.common.provenance import write_table_result


@dataclass
class NetworkBenchArgs:
    """Env steps of the urban corridor on highway-env's road network and on the corridor's."""

    traffic: list[str] = field(default_factory=lambda: ["empty", "regular", "dense"])
    routes: int = 3  # seeded routes per traffic level (seeds 0, 1, ...), each to its end
    out: str = "eval/results/throughput"
    name: str = "driving_network"


def time_level(traffic: str, routes: int) -> dict:
    from highway_env.road.road import RoadNetwork

    import lerobot_primenet.envs.urban_driving as urban_driving
    from lerobot_primenet.experts.driving import DrivingExpert

    corridor = urban_driving.corridor_network

    def stock(lanes, length, speed_limit):
        return RoadNetwork.straight_road_network(lanes=lanes, length=length, speed_limit=speed_limit)

    options = {"signals": "heads", "view": "forward", "frame_height": 32, "frame_width": 64}
    envs = {
        name: urban_driving.make_urban_driving_env(traffic=traffic, **options)
        for name in ("stock", "corridor")
    }
    networks = {"stock": stock, "corridor": corridor}
    expert, seconds, steps, same = DrivingExpert(), dict.fromkeys(envs, 0.0), 0, True
    try:
        for seed in range(routes):
            infos = {}
            for name, env in envs.items():
                urban_driving.corridor_network = networks[name]  # what the reset builds its road from
                obs, _ = env.reset(seed=seed)
                infos[name] = env._info(obs)
            done = False
            while not done:
                action = expert(infos["stock"]["true_observation"])
                results = {}
                for name, env in envs.items():
                    start = time.perf_counter()
                    results[name] = env.step(action)
                    seconds[name] += time.perf_counter() - start
                (obs_a, reward_a, *ends_a, infos["stock"]), (obs_b, reward_b, *ends_b, infos["corridor"]) = (
                    results.values()
                )
                same = (
                    same
                    and np.array_equal(obs_a["pixels"]["top"], obs_b["pixels"]["top"])
                    and reward_a == reward_b
                )
                same = same and ends_a == ends_b and infos["stock"]["outcome"] == infos["corridor"]["outcome"]
                done, steps = any(ends_a) or any(ends_b), steps + 1
    finally:
        urban_driving.corridor_network = corridor
        for env in envs.values():
            env.close()
    stock_ms, corridor_ms = (1000 * seconds[name] / steps for name in ("stock", "corridor"))
    return {
        "traffic": traffic,
        "env steps": steps,
        "ms per step, highway-env's network": stock_ms,
        "ms per step, the corridor's": corridor_ms,
        "ratio": stock_ms / corridor_ms,
        "same frames, rewards and outcomes": same,
    }


def main(argv: list[str] | None = None) -> pd.DataFrame:
    args = draccus.parse(NetworkBenchArgs, args=argv)
    table = pd.DataFrame([time_level(traffic, args.routes) for traffic in args.traffic])
    title = (
        f"Urban corridor env steps (forward view, 32x64, signal heads), highway-env's straight road network "
        f"against the corridor's ({args.routes} expert-driven routes per traffic level, steps interleaved, one run)"
    )
    write_table_result("eval/bench_driving_network.py", argv, args, title, table)
    return table


if __name__ == "__main__":
    main()
