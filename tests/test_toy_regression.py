"""The 1-D regression experiment at a small budget: priming decides which function is extrapolated."""

from __future__ import annotations

from lerobot_primenet.bench import toy_regression


def test_priming_steers_extrapolation(tmp_path):
    rmse = toy_regression.main(["--seeds=1", "--epochs=600", f"--out={tmp_path}"])
    # In distribution every model fits the data (noise std 0.1).
    for zeta in ("0", "x^4", "x^5"):
        assert rmse[zeta]["iid_f1"]["mean"] < 0.2
    # Out of distribution the priming variable picks the function.
    assert rmse["x^5"]["ood_f1"]["mean"] < 0.5 * rmse["x^5"]["ood_f2"]["mean"]
    assert rmse["x^4"]["ood_f2"]["mean"] < 0.5 * rmse["x^4"]["ood_f1"]["mean"]
    assert rmse["x^5"]["ood_f1"]["mean"] < 0.5 * rmse["0"]["ood_f1"]["mean"]
    assert (tmp_path / "learned_curves.png").exists() and (tmp_path / "table.md").exists()
