"""``eval/bench_stock_sizes.py`` times a stock policy at several sizes through the sweep's calibration and
names the largest whose converged run's cap fits the time allowed."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

SMALL = {
    "dim_model": 16,
    "n_heads": 2,
    "dim_feedforward": 32,
    "n_encoder_layers": 1,
    "n_vae_encoder_layers": 1,
}


def stock_sizes_main():
    return runpy.run_path(str(REPO / "eval" / "bench_stock_sizes.py"))["main"]


def _sweep(tmp_path) -> Path:
    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 30,
        "batch_size": 8,
        "eval_episodes": 1,
        "benchmarks": [
            {
                "name": "hopper_nv",
                "task": "Hopper-v5",
                "pomdp": "noisy_velocity",
                "frames": 60,
                "episode_length": 10,
                "demonstrator": "random",
            }
        ],
        "methods": [
            {
                "name": "act_converged",
                "policy_type": "act",
                "observation_keys": ["agent_pos", "environment_state"],
                "overrides": {"chunk_size": 4, "n_action_steps": 1, "pretrained_backbone_weights": None},
                "budget": "converged",
                "early_stopping": {"every": 2, "patience": 2, "max_steps": 1000},
            }
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    return path


@pytest.mark.slow
def test_each_size_is_timed_and_the_largest_that_fits_is_named(tmp_path):
    sweep = _sweep(tmp_path)
    sizes = json.dumps([SMALL, {"dim_model": 32, "n_heads": 2, "dim_feedforward": 64}])
    args = [f"--config={sweep}", "--benchmark=hopper_nv", "--method=act_converged", f"--sizes={sizes}"]
    rows = stock_sizes_main()([*args, "--steps=3", "--max_hours=100", f"--out={tmp_path}", "--name=sizes"])
    assert [row["size"] for row in rows] == json.loads(sizes)
    assert rows[0]["parameters"] < rows[1]["parameters"]
    for row in rows:  # the cap is the method's max_steps
        assert row["s_per_step"] > 0 and row["hours_at_cap"] == pytest.approx(1000 * row["s_per_step"] / 3600)
        assert row["fits"]
    meta = json.loads((tmp_path / "sizes.json").read_text())
    assert meta["cap_steps"] == 1000 and meta["largest_fitting"] == meta["chosen"] == rows[1]["size"]
    text = (tmp_path / "sizes.md").read_text()
    assert "Largest size that fits" in text and 'Every size: {"n_heads": 2}.' in text
    assert not list((tmp_path / "bench").glob(".sizes_*"))  # the timing runs are removed


@pytest.mark.slow
def test_where_no_size_fits_the_smallest_is_chosen(tmp_path):
    args = [f"--config={_sweep(tmp_path)}", "--benchmark=hopper_nv", "--method=act_converged", "--steps=3"]
    rows = stock_sizes_main()(
        [*args, f"--sizes=[{json.dumps(SMALL)}, {{}}]", "--max_hours=0", f"--out={tmp_path}"]
    )
    assert not any(row["fits"] for row in rows)
    meta = json.loads((tmp_path / "stock_sizes.json").read_text())
    assert meta["largest_fitting"] is None and meta["chosen"] == SMALL
    assert (
        "No size fits: the converged anchor trains the smallest" in (tmp_path / "stock_sizes.md").read_text()
    )


def test_an_unknown_method_is_refused_with_the_sweeps_methods(tmp_path):
    with pytest.raises(ValueError, match="act_converged"):
        stock_sizes_main()([f"--config={_sweep(tmp_path)}", "--benchmark=hopper_nv", "--method=acts"])


@pytest.mark.slow
def test_a_size_the_policy_refuses_fails_with_the_training_error(tmp_path):
    args = [f"--config={_sweep(tmp_path)}", "--benchmark=hopper_nv", "--method=act_converged", "--steps=3"]
    with pytest.raises(RuntimeError, match="timing run of act_converged on hopper_nv failed"):
        stock_sizes_main()([*args, '--sizes=[{"no_such_setting": 1}]', f"--out={tmp_path}"])
