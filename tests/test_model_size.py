"""Model sizes for the tables: the weight count read from a saved policy, and the sweep's record of them
that outlives the checkpoints."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
from primenet_test_utils import build_policy
from safetensors.torch import load_file

from lerobot_primenet.bench.config import run_dir, trained_checkpoint
from lerobot_primenet.bench.model_size import SIZES_FILE, parameter_count, update_model_sizes


def test_parameter_count_is_the_saved_weights(state_dataset, tmp_path):
    policy, _, _ = build_policy(state_dataset)
    policy.save_pretrained(tmp_path / "ckpt")
    saved = load_file(tmp_path / "ckpt" / "model.safetensors")
    assert parameter_count(tmp_path / "ckpt") == sum(t.numel() for t in saved.values())
    assert parameter_count(tmp_path / "ckpt") >= sum(p.numel() for p in policy.parameters())
    with pytest.raises(FileNotFoundError, match="not a saved policy"):
        parameter_count(tmp_path)


def _sweep(tmp_path):
    method = SimpleNamespace(name="primenet")
    return SimpleNamespace(
        out=str(tmp_path / "sweep"),
        benchmarks=[SimpleNamespace(name="bench")],
        methods=[method],
        seeds_of=lambda m: [0, 1],
    )


def _finish(cfg, seed, checkpoint=None, metrics=True):
    run = run_dir(cfg, "bench", "primenet", seed)
    run.mkdir(parents=True)
    (run / "trained.json").write_text(
        json.dumps({"checkpoint": str(checkpoint or run / "gone"), "train_s": 1.0})
    )
    if metrics:
        (run / "metrics.json").write_text("{}")
    return run


def test_sizes_come_from_a_finished_run_and_outlive_its_checkpoint(state_dataset, tmp_path):
    policy, _, _ = build_policy(state_dataset)
    policy.save_pretrained(tmp_path / "ckpt")
    cfg = _sweep(tmp_path)
    _finish(cfg, 0, tmp_path / "ckpt", metrics=False)  # still evaluating: not counted yet
    assert update_model_sizes(cfg) == {}
    assert not (tmp_path / "sweep" / SIZES_FILE).exists()
    _finish(cfg, 1, tmp_path / "ckpt")
    expected = {"bench": {"primenet": parameter_count(tmp_path / "ckpt")}}
    assert update_model_sizes(cfg) == expected
    (tmp_path / "ckpt" / "model.safetensors").unlink()  # the checkpoint is gone, the record stays
    assert update_model_sizes(cfg) == expected
    assert json.loads((tmp_path / "sweep" / SIZES_FILE).read_text()) == expected


def test_a_record_names_its_checkpoint_relative_to_the_run_and_older_absolute_ones_still_load(tmp_path):
    run = tmp_path / "here/runs/bench/primenet/seed0"
    run.mkdir(parents=True)
    record = run / "trained.json"
    record.write_text(json.dumps({"checkpoint": "train/checkpoints/last/pretrained_model"}))
    assert trained_checkpoint(run) == run / "train/checkpoints/last/pretrained_model"
    # an older record: the absolute path of another machine's run folder, read as the same place here
    elsewhere = "/gone/machine/runs/bench/primenet/seed0/train/checkpoints/last/pretrained_model"
    record.write_text(json.dumps({"checkpoint": elsewhere}))
    assert trained_checkpoint(run) == run / "train/checkpoints/last/pretrained_model"
    # an absolute path that exists on this machine is taken as it is
    (tmp_path / "ckpt").mkdir()
    record.write_text(json.dumps({"checkpoint": str(tmp_path / "ckpt")}))
    assert trained_checkpoint(run) == tmp_path / "ckpt"
