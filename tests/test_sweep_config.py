"""Sweep configs composed from named task and method pieces, and the committed tables they reproduce."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from lerobot_primenet.bench.config import Benchmark, Method, SweepConfig, compose, merge
from lerobot_primenet.bench.model_size import SIZES_FILE

REPO = Path(__file__).resolve().parents[1]
SWEEPS = sorted((REPO / "configs").glob("*.json"))


def test_a_piece_is_used_by_name_changed_field_by_field_and_may_use_another(tmp_path):
    (tmp_path / "methods").mkdir()
    (tmp_path / "tasks").mkdir()
    (tmp_path / "methods/pn.json").write_text(
        json.dumps({"name": "pn", "policy_type": "primenet", "overrides": {"fusion": "output"}})
    )
    (tmp_path / "tasks/hop.json").write_text(json.dumps({"name": "hop", "task": "Hopper-v5", "frames": 20}))
    (tmp_path / "tasks/hop_po.json").write_text(
        json.dumps({"use": "hop", "name": "hop_po", "env_options": {"frame_skip": 1}})
    )
    sweep = {
        "benchmarks": ["hop", {"use": "hop_po", "env_options": {"contact_forces": True}}],
        "methods": [
            "pn",
            {"use": "pn", "name": "pn_late", "overrides": {"fusion": "late", "n_obs_steps": 2}},
        ],
    }
    (tmp_path / "sweep.json").write_text(json.dumps(sweep))
    cfg = SweepConfig.load(tmp_path / "sweep.json")
    assert cfg.benchmarks[0] == Benchmark(name="hop", task="Hopper-v5", frames=20)
    assert cfg.benchmarks[1].name == "hop_po"
    assert cfg.benchmarks[1].env_options == {"frame_skip": 1, "contact_forces": True}
    assert cfg.methods[0] == Method(name="pn", policy_type="primenet", overrides={"fusion": "output"})
    assert cfg.methods[1].overrides == {"fusion": "late", "n_obs_steps": 2}


def test_unknown_and_looping_pieces_are_refused_by_name(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"use": "b"}))
    (tmp_path / "b.json").write_text(json.dumps({"use": "a"}))
    with pytest.raises(FileNotFoundError, match="No piece 'c'.*pieces there: \\['a', 'b'\\]"):
        compose("c", tmp_path)
    with pytest.raises(ValueError, match="loop"):
        compose("a", tmp_path)


def test_merge_keeps_the_base_order_and_changes_nested_keys_only():
    merged = merge({"x": 1, "d": {"a": 1, "b": 2}}, {"d": {"b": 3, "c": 4}, "y": 5})
    assert merged == {"x": 1, "d": {"a": 1, "b": 3, "c": 4}, "y": 5}
    assert list(merged["d"]) == ["a", "b", "c"]


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_every_sweep_config_loads_and_names_each_run_once(path):
    cfg = SweepConfig.load(path)
    assert len({b.name for b in cfg.benchmarks}) == len(cfg.benchmarks)
    assert len({m.name for m in cfg.methods}) == len(cfg.methods)


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_committed_table_regenerates_from_its_run_files(path, tmp_path, monkeypatch):
    """The table and results of every committed sweep are what its runs' metrics give (only the line
    saying which command, commit and date made it may change)."""
    from lerobot_primenet.bench.report import aggregate

    monkeypatch.chdir(REPO)  # compare_with names other sweeps' folders relative to the repository
    committed = REPO / json.loads(path.read_text())["out"]
    if not (committed / "results.json").exists():
        pytest.skip(f"{committed} has no results yet")
    out = tmp_path / committed.name
    for metrics in committed.glob("runs/*/*/seed*/metrics.json"):
        target = out / metrics.relative_to(committed)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(metrics, target)
        if metrics.with_name("run.log").exists():  # the final training losses come from the run logs
            shutil.copy(metrics.with_name("run.log"), target.with_name("run.log"))
    if (committed / SIZES_FILE).exists():  # the model sizes outlive the checkpoints they were read from
        shutil.copy(committed / SIZES_FILE, out / SIZES_FILE)
    aggregate(SweepConfig.load(path, out), path.relative_to(REPO))
    table = (out / "table.md").read_text().splitlines()
    assert table[:-1] == (committed / "table.md").read_text().splitlines()[:-1]
    ours, theirs = (json.loads((d / "results.json").read_text()) for d in (out, committed))
    ours["config"]["out"] = theirs["config"]["out"]
    assert ours["results"] == theirs["results"]
    assert ours["config"] == theirs["config"] == json.loads(json.dumps(SweepConfig.load(path).record()))
