"""Driving demonstrations, measured: recording time and size of the default dataset, PNG-image vs video
storage for loading 7-frame histories, and how strongly the previous action predicts the next one
(the copycat shortcut's signal).

    python eval/driving_dataset.py                    # the default 100k frames (mixed traffic, DART)
    python eval/driving_dataset.py --frames=5000      # quicker

Writes eval/results/driving_dataset/{table.md,results.json}; the datasets go under
eval/results/driving_dataset/datasets/ (git-ignored).
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
import torch

from lerobot_primenet.common.provenance import provenance, write_result
from lerobot_primenet.common.tables import markdown_lines
from lerobot_primenet.datasets import expert_actor, record_dataset
from lerobot_primenet.envs import UrbanDrivingEnv
from lerobot_primenet.envs.configuration_urban_driving import DRIVING_DART_NOISE as DRIVING_DART
from lerobot_primenet.experts.driving import DrivingExpert

ROOT = Path(__file__).resolve().parents[1]
KEY = "observation.images.top"


@dataclass
class DrivingDatasetArgs:
    """Recording time and size of the default driving dataset, image vs video storage, copycat signal."""

    frames: int = 100_000  # frames of the default dataset (mixed traffic, DART)
    storage_frames: int = 3000  # size of the image-vs-video pair
    load_samples: int = 300  # random 7-frame windows loaded to time each storage
    out: str = str(ROOT / "eval/results/driving_dataset")  # table.md, results.json and datasets/


def record(root: Path, frames: int, video: bool) -> tuple[float, int]:
    if root.exists():
        shutil.rmtree(root)
    start = time.perf_counter()
    record_dataset(
        UrbanDrivingEnv(traffic="mixed"),
        expert_actor(DrivingExpert()),
        f"local/{root.name}",
        root,
        frames,
        seed=0,
        actor_name="expert:rule",
        action_noise_std=DRIVING_DART["std"],
        action_noise_fraction=DRIVING_DART["fraction"],
        use_videos=video,
    )
    seconds = time.perf_counter() - start
    return seconds, sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def load_rate(root: Path, samples: int, history: int = 7) -> float:
    """Samples/s of LeRobotDataset.__getitem__ with a ``history``-frame window (lerobot-train's path)."""
    from lerobot.datasets import LeRobotDataset

    deltas = {KEY: [k / 5 for k in range(1 - history, 1)]}
    dataset = LeRobotDataset(f"local/{root.name}", root=root, delta_timestamps=deltas)
    rng = np.random.default_rng(0)
    indices = rng.integers(0, dataset.num_frames, samples)
    dataset[int(indices[0])]  # warm up (decoder, file handles)
    start = time.perf_counter()
    for i in indices:
        dataset[int(i)]
    return samples / (time.perf_counter() - start)


def previous_action_r2(root: Path) -> list[float]:
    """R^2 of a per-dimension linear fit a_t ~ a_{t-1} within episodes: the copycat signal."""
    from lerobot.datasets import LeRobotDataset

    hf = LeRobotDataset(f"local/{root.name}", root=root).hf_dataset
    actions = torch.stack(list(hf["action"])).numpy()
    episodes = np.asarray(hf["episode_index"])
    same = episodes[1:] == episodes[:-1]
    prev, cur = actions[:-1][same], actions[1:][same]
    r2 = []
    for d in range(actions.shape[1]):
        slope, intercept = np.polyfit(prev[:, d], cur[:, d], 1)
        residual = cur[:, d] - (slope * prev[:, d] + intercept)
        r2.append(float(1 - residual.var() / cur[:, d].var()))
    return r2


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(DrivingDatasetArgs, args=argv)
    prov = provenance("python eval/driving_dataset.py", argv)  # the commit the run starts from
    out = Path(args.out)
    work = out / "datasets"
    storage = {}
    for video in (False, True):
        name = "video" if video else "image"
        seconds, size = record(work / f"storage_{name}", args.storage_frames, video)
        storage[name] = {
            "record_s": seconds,
            "bytes": size,
            "load_samples_per_s": load_rate(work / f"storage_{name}", args.load_samples),
        }
    seconds, size = record(work / "default", args.frames, video=False)
    r2 = previous_action_r2(work / "default")
    from lerobot.datasets import LeRobotDataset

    default = LeRobotDataset("local/default", root=work / "default")
    result = {
        "default": {
            "frames": default.num_frames,
            "episodes": default.num_episodes,
            "record_s": seconds,
            "bytes": size,
            "previous_action_r2": {"steer": r2[0], "accel": r2[1]},
        },
        "storage": storage,
        **prov,
    }
    faster = max(storage, key=lambda k: storage[k]["load_samples_per_s"])
    lines = [
        f"Default driving dataset: {default.num_frames} frames, {default.num_episodes} routes (mixed traffic, DART "
        f"bursts on {DRIVING_DART['fraction']:.0%} of steps), recorded in {seconds:.0f} s, "
        f"{size / 2**20:.1f} MiB as PNG images.",
        "",
        f"Previous-action R^2 (linear a_t ~ a_(t-1)): steer {r2[0]:.3f}, accel {r2[1]:.3f}.",
        "",
        f"Storage, {args.storage_frames} frames each, loading {args.load_samples} random 7-frame windows through "
        "LeRobotDataset (lerobot-train's path; video decoded with PyAV, torchcodec cannot load here):",
        "",
    ]
    rows = [
        [name, f"{s['record_s']:.0f}", f"{s['bytes'] / 2**20:.1f}", f"{s['load_samples_per_s']:.0f}"]
        for name, s in storage.items()
    ]
    lines += markdown_lines(pd.DataFrame(rows, columns=["storage", "record s", "MiB", "7-frame samples/s"]))
    lines += [
        "",
        f"Faster to load through LeRobotDataset here: {faster}. The recorder stores PNG images unless given "
        "`--video`: the benchmarks' in-memory fast path decodes every frame once, and it reads image datasets.",
        "",
        f"Command: `{result['command']}`, commit {result['commit']}, {result['date']}.",
    ]
    write_result(out, result, lines)
    return result


if __name__ == "__main__":
    main()
