"""What rendering costs in `lerobot-eval` on the mujoco_pomdp env type.

    python eval/bench_eval_render.py --task=Hopper-v5 --episodes=10

Trains a small PrimeNet checkpoint with `lerobot-train` on recorded data (a random demonstrator:
this measures the evaluation machinery, not the policy), then times `lerobot-eval` for the same
episodes with every frame rendered, every 25th frame rendered, and no rendering (``--render_every``).
Writes ``eval_render_<task>.md/.json`` to ``--out`` (default ``eval/results``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import pandas as pd

from lerobot_primenet.common.provenance import provenance, write_named_result
from lerobot_primenet.common.tables import markdown_lines

BIN = Path(sys.executable).parent


@dataclass
class RenderArgs:
    """Wall time of `lerobot-eval` on mujoco_pomdp with every frame, every n-th frame or no frame rendered."""

    task: str = "Hopper-v5"  # MuJoCo task of the recorded data, the checkpoint and the evaluation
    episodes: int = 10  # lerobot-eval episodes per rendering setting
    batch_size: int = 10  # lerobot-eval --eval.batch_size
    # the --env.render_every settings timed, in order (1: every frame, 0: no rendering)
    render_every: list[int] = field(default_factory=lambda: [1, 25, 0])
    out: str = "eval/results"  # folder of eval_render_<task>.md/.json


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(RenderArgs, args=argv)

    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    work = Path(tempfile.mkdtemp())
    record_dataset(MujocoPOMDPEnv(task=args.task), None, "local/render", work / "dataset", 1000, seed=0)
    subprocess.run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=primenet",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/render",
            f"--dataset.root={work / 'dataset'}",
            "--dataset.use_imagenet_stats=false",
            "--steps=50",
            "--batch_size=32",
            "--save_freq=50",
            "--env_eval_freq=0",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={work / 'train'}",
        ],
        check=True,
        capture_output=True,
    )
    checkpoint = work / "train/checkpoints/last/pretrained_model"
    rows = []
    for every in args.render_every:
        out = work / f"eval_{every}"
        start = time.time()
        subprocess.run(
            [
                str(BIN / "lerobot-eval"),
                f"--policy.path={checkpoint}",
                "--policy.device=cpu",
                "--env.type=mujoco_pomdp",
                f"--env.task={args.task}",
                f"--env.render_every={every}",
                f"--eval.n_episodes={args.episodes}",
                f"--eval.batch_size={args.batch_size}",
                "--seed=0",
                f"--output_dir={out}",
            ],
            check=True,
            capture_output=True,
        )
        wall = time.time() - start
        overall = json.loads((out / "eval_info.json").read_text())["overall"]
        rows.append(
            {
                "render_every": every,
                "wall_s": round(wall, 1),
                "eval_s": round(overall["eval_s"], 1),
                "avg_sum_reward": overall["avg_sum_reward"],
                "n_episodes": overall["n_episodes"],
            }
        )
    meta = {**provenance("python eval/bench_eval_render.py", argv), "task": args.task}
    label = {0: "no rendering", 1: "every frame"}
    lines = [
        f"`lerobot-eval` on {args.task}, {args.episodes} episodes, batch {args.batch_size}, 128x128 frames",
        "",
    ]
    table_rows = [
        [
            label.get(r["render_every"], f"every {r['render_every']}th frame"),
            r["wall_s"],
            r["eval_s"],
            f"{r['avg_sum_reward']:.1f}",
        ]
        for r in rows
    ]
    columns = ["rendering", "wall time (s)", "eval_s (s)", "avg return"]
    lines += markdown_lines(pd.DataFrame(table_rows, columns=columns).astype(str))
    stem = f"eval_render_{args.task.split('-')[0].lower()}"
    write_named_result(Path(args.out), stem, meta, {"rows": rows}, lines)


if __name__ == "__main__":
    main()
