"""Each method's model size in a sweep, so a table can state it next to the method's row.

A method's size is the number of weights in one of its finished runs' checkpoints (every seed of a method
builds the same network). Checkpoints are not committed, so the counts are kept in
``<out>/model_sizes.json``: an entry is added the first time a finished run's checkpoint is there and is
never dropped when the checkpoints are gone."""

from __future__ import annotations

import json
import math
from pathlib import Path

from .config import TRAINED_FILE, SweepConfig, run_dir, trained_checkpoint

SIZES_FILE = "model_sizes.json"
WEIGHTS_FILE = "model.safetensors"


def parameter_count(pretrained_model: str | Path) -> int:
    """The number of weights in a saved policy (``pretrained_model/model.safetensors``), read from the
    file's header without loading the tensors."""
    from safetensors import safe_open

    weights = Path(pretrained_model) / WEIGHTS_FILE
    if not weights.is_file():
        raise FileNotFoundError(f"{weights} does not exist: not a saved policy folder.")
    with safe_open(str(weights), framework="pt") as tensors:
        return sum(math.prod(tensors.get_slice(key).get_shape()) for key in tensors.keys())


def _finished_checkpoint(run: Path) -> Path | None:
    """The final checkpoint of a finished run (one with ``metrics.json``), None where it is not on disk."""
    if not ((run / "metrics.json").exists() and (run / TRAINED_FILE).exists()):
        return None
    checkpoint = trained_checkpoint(run)
    return checkpoint if (checkpoint / WEIGHTS_FILE).is_file() else None


def update_model_sizes(cfg: SweepConfig) -> dict[str, dict[str, int]]:
    """``{benchmark: {method: parameters}}`` from ``<out>/model_sizes.json``, first adding the methods it
    lacks whose finished runs still have a checkpoint; the file is rewritten only when an entry is added."""
    path = Path(cfg.out) / SIZES_FILE
    sizes: dict[str, dict[str, int]] = json.loads(path.read_text()) if path.exists() else {}
    added = False
    for bench in cfg.benchmarks:
        for method in cfg.methods:
            if method.name in sizes.get(bench.name, {}):
                continue
            for seed in cfg.seeds_of(method):
                checkpoint = _finished_checkpoint(run_dir(cfg, bench.name, method.name, seed))
                if checkpoint is not None:
                    sizes.setdefault(bench.name, {})[method.name] = parameter_count(checkpoint)
                    added = True
                    break
    if added:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(sizes, indent=2, sort_keys=True) + "\n")
    return sizes
