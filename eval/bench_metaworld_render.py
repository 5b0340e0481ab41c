"""What the ``metaworld_small`` env type's ``reflections`` option costs: env steps with and without it.

    python eval/bench_metaworld_render.py --image_size=96 --steps=200 --rounds=3

For each task, two envs of the type (reflections on: the stock renderer's; off: the type's default) take
the same seeded reset and the same random actions, one step each in turn (so background load hits both
alike), on one thread. Reports the milliseconds per env step of each, their ratio, and whether every frame
and hand state agreed. Writes ``metaworld_render.md/.json`` to ``--out``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import draccus
import numpy as np
import pandas as pd

from lerobot_primenet.common.provenance import write_table_result


@dataclass
class RenderBenchArgs:
    """Env steps of ``metaworld_small`` with and without the materials' reflections."""

    tasks: list[str] = field(default_factory=lambda: ["push-v3", "pick-place-v3", "door-open-v3"])
    image_size: int = 96
    steps: int = 200  # env steps per round and env (one episode's worth: the sweep cuts episodes at 200)
    rounds: int = 3  # a fresh seeded episode each round
    out: str = "eval/results/throughput"
    name: str = "metaworld_render"


def time_task(task: str, args: RenderBenchArgs) -> dict:
    from lerobot_primenet.envs.metaworld_small import SmallMetaworldEnv

    envs = {on: SmallMetaworldEnv(task, image_size=args.image_size, reflections=on) for on in (True, False)}
    seconds = dict.fromkeys(envs, 0.0)
    same = True
    rng = np.random.default_rng(0)
    for round_ in range(args.rounds):
        observations = {on: env.reset(seed=round_)[0] for on, env in envs.items()}
        for _ in range(args.steps):
            action = rng.uniform(-1, 1, 4).astype(np.float32)
            for on, env in envs.items():
                start = time.perf_counter()
                observations[on] = env.step(action)[0]
                seconds[on] += time.perf_counter() - start
            same = same and all(
                np.array_equal(observations[True][k], observations[False][k]) for k in observations[True]
            )
    for env in envs.values():
        env.close()
    steps = args.steps * args.rounds
    on, off = (1000 * seconds[flag] / steps for flag in (True, False))
    return {
        "task": task,
        "ms per step, reflections on": on,
        "ms per step, off": off,
        "on / off": on / off,
        "same frames and states": same,
    }


def main(argv: list[str] | None = None) -> pd.DataFrame:
    args = draccus.parse(RenderBenchArgs, args=argv)
    table = pd.DataFrame([time_task(task, args) for task in args.tasks])
    title = (
        f"`metaworld_small` env steps at {args.image_size} px, with and without reflections "
        f"({args.rounds} seeded episodes of {args.steps} random-action steps per task, steps interleaved, one run)"
    )
    write_table_result("eval/bench_metaworld_render.py", argv, args, title, table)
    return table


if __name__ == "__main__":
    main()
