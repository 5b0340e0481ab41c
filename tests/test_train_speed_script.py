"""``eval/bench_train_speed.py`` times every method on the env and policy flags of a sweep's benchmark
piece, whatever its env type, in this process."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def train_speed_main():
    return runpy.run_path(str(REPO / "eval" / "bench_train_speed.py"))["main"]


@pytest.mark.parametrize("benchmark", ["hopper_noisy_velocity", "driving_forward_small"])
def test_train_speed_times_each_method_with_the_benchmarks_flags(benchmark, tmp_path):
    main = train_speed_main()
    args = ["--methods=[bc, primenet]", "--steps=2", "--rounds=1", "--batch_size=4", "--frames=40"]
    results = main([*args, f"--benchmark={benchmark}", f"--out={tmp_path}", "--name=speed"])
    assert set(results) == {"bc", "primenet"}
    assert results["bc"]["relative_to_bc"] == 1.0
    assert all(r["steps_per_s"] > 0 and r["parameters"] > 0 for r in results.values())
    meta = json.loads((tmp_path / "speed.json").read_text())
    assert meta["benchmark"] == benchmark
    if benchmark == "driving_forward_small":  # the benchmark's every-method flags reach the policies
        assert meta["overrides"]["n_obs_steps"] == 7
        assert meta["overrides"]["image_encoder_channels"] == [32, 64]
    assert f"`{benchmark}`" in (tmp_path / "speed.md").read_text()


def test_train_speed_names_the_known_pieces_of_an_unknown_benchmark(tmp_path):
    with pytest.raises(FileNotFoundError, match="hopper_noisy_velocity"):
        train_speed_main()(["--benchmark=no_such_benchmark", f"--out={tmp_path}"])
