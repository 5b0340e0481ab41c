"""Where a driving sweep's evaluation spends its time: simulation, rendering, the policy, LeRobot's rollout.

    python eval/profile_driving_eval.py --checkpoint=CKPT --episodes=10

Evaluates one checkpoint as a sweep's evaluation point does (``evaluate_point``: every traffic level of
the benchmark, ``episodes`` routes each, ``batch_size`` envs side by side, the sweep's seeds) in a child
process sampled by py-spy on one core, and puts each sample in one phase by the frames on its stack
(:data:`PHASES`, first match wins). Writes ``driving_eval_profile.md/.json`` into ``--out``: seconds and
share per phase, env steps per second, and each level's evaluation seconds.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import draccus
import pandas as pd
from profile_run import frame, parse_raw

from lerobot_primenet.common.provenance import provenance, write_named_result
from lerobot_primenet.common.tables import markdown_lines

# (phase, regex on one frame); a sample belongs to the first phase that matches any frame of its stack
PHASES = [
    ("env: traffic simulation", frame("_simulate", "lerobot_primenet/envs/")),
    ("env: rendering the frame", frame("observe|render_frame", "lerobot_primenet/envs/")),
    ("env: reset (new route)", frame("reset", "lerobot_primenet/envs/")),
    ("env: step bookkeeping", frame("step", "(lerobot_primenet/envs|gymnasium|lerobot/envs)/")),
    ("policy (select_action)", frame("select_action")),
    ("LeRobot rollout overhead", frame("rollout|eval_policy")),
    ("env build / close", frame("create_envs|close|make_env_pre_post_processors")),
    ("checkpoint load", frame("load_checkpoint")),
    ("imports", frame("<module>|_find_and_load|exec_module")),
]
COMPILED = [(name, re.compile(pattern)) for name, pattern in PHASES]
# the phases inside LeRobot's rollout loop (the shares are of their sum)
ROLLOUT_PHASES = ("env:", "policy", "LeRobot")
EVALUATE = """
import json, sys
from lerobot_primenet.bench.config import SweepConfig
from lerobot_primenet.bench.evaluate import evaluate_point
cfg = SweepConfig.load(sys.argv[1])
bench, method = cfg.benchmark(sys.argv[2]), cfg.method(sys.argv[3])
result = evaluate_point(sys.argv[4], bench.evaluation_env_config(method), int(sys.argv[5]), int(sys.argv[6]),
                        100_000 + 1000 * int(sys.argv[7]), bench.suite_names())
open(sys.argv[8], "w").write(json.dumps(result))
"""


@dataclass
class DrivingEvalProfileArgs:
    """One checkpoint's evaluation point on a driving benchmark, profiled."""

    checkpoint: str = ""  # a pretrained_model folder trained on the benchmark
    config: str = "configs/paper_driving.json"  # the sweep whose evaluation is profiled
    benchmark: str = "driving_forward_small"
    method: str = "primenet"  # the method whose env layout the checkpoint was trained on
    seed: int = 0  # the run seed of the evaluation's route seeds (100000 + 1000 * seed + i)
    episodes: int = 10  # routes per traffic level
    batch_size: int = 10  # envs stepped side by side (the sweeps' eval_batch_size)
    rate: int = 50  # py-spy samples per second
    core: int = 0  # the core the evaluation is pinned to
    out: str = "eval/results/throughput"  # folder of driving_eval_profile.md/.json


def main(argv: list[str] | None = None) -> None:
    args = draccus.parse(DrivingEvalProfileArgs, args=argv)
    if not Path(args.checkpoint, "config.json").exists():
        raise FileNotFoundError(f"--checkpoint={args.checkpoint!r} is not a pretrained_model folder.")
    work = Path(tempfile.mkdtemp())
    result_file, raw = work / "result.json", work / "profile.txt"
    spy = [str(Path(sys.executable).parent / "py-spy"), "record", "--nonblocking", "-r", str(args.rate)]
    spy += ["--format", "raw", "-o", str(raw), "--", sys.executable, "-c", EVALUATE, args.config]
    spy += [args.benchmark, args.method, args.checkpoint, str(args.episodes), str(args.batch_size)]
    spy += [str(args.seed), str(result_file)]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    load_start = os.getloadavg()
    subprocess.run(["taskset", "-c", str(args.core), *spy], check=True, env=env, stdout=subprocess.DEVNULL)
    load_end = os.getloadavg()
    result = json.loads(result_file.read_text())
    phases: Counter = Counter()
    for per_phase in parse_raw(raw, args.rate, COMPILED).values():
        phases.update(per_phase)
    levels = result.get("levels", {"": result})
    in_rollout = {name: s for name, s in phases.items() if name.startswith(ROLLOUT_PHASES)}
    rollout_s = sum(in_rollout.values())
    meta = provenance("python eval/profile_driving_eval.py", argv)
    meta.update(
        {k: v for k, v in vars(args).items() if k not in ("out", "core", "rate")},
        load_start=load_start,
        load_end=load_end,
    )
    rows = [
        {
            "phase": name,
            "s": round(s, 1),
            "% of the rollout": round(100 * s / rollout_s, 1) if name in in_rollout else None,
        }
        for name, s in sorted(phases.items(), key=lambda kv: -kv[1])
    ]
    level_rows = [
        {
            "traffic": name,
            "routes": r["n_episodes"],
            "eval_s": round(r["eval_s"], 1),
            "success %": r["pc_success"],
        }
        for name, r in levels.items()
    ]
    lines = [
        f"# Driving evaluation profile: {args.benchmark}, {args.method}, {args.episodes} routes per level",
        "",
        f"Checkpoint `{args.checkpoint}`; {args.batch_size} envs side by side, one torch thread, pinned to one"
        f" core. Load average (1/5/15 min) at start {load_start}, at end {load_end}.",
        "",
        *markdown_lines(pd.DataFrame(rows)),
        "",
        *markdown_lines(pd.DataFrame(level_rows)),
    ]
    write_named_result(
        Path(args.out), "driving_eval_profile", meta, {"phases": rows, "levels": level_rows}, lines
    )


if __name__ == "__main__":
    main()
