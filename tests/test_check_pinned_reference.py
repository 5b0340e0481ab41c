"""eval/check_pinned_reference.py: a pinned tree whose compare_with results lack finished reference runs
of the checkout is refused, one that has them all (or a config without compare_with) is not."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = "configs/anchors.json"


def _tree(root: Path, runs: list[str], compare_with: bool = True, budget: str = "equal_compute") -> Path:
    config = {"out": "eval/results/anchors", "methods": ["act_anchor", {"name": "bc", "policy_type": "bc"}]}
    if compare_with:
        config["compare_with"] = {"results": "eval/results/paper", "methods": ["primenet"]}
    (root / "configs/methods").mkdir(parents=True)
    (root / CONFIG).write_text(json.dumps(config))
    (root / "configs/methods/act_anchor.json").write_text(
        json.dumps({"name": "act_anchor", "budget": budget})
    )
    for run in runs:
        folder = root / "eval/results/paper/runs" / run
        folder.mkdir(parents=True)
        (folder / "metrics.json").write_text("{}")
    (root / "eval/results/paper/runs/b/primenet/seed9").mkdir(parents=True)  # in flight: no metrics.json
    return root


def test_a_pinned_tree_missing_reference_runs_is_refused(tmp_path, capsys):
    script = runpy.run_path(str(REPO / "eval/check_pinned_reference.py"))
    checkout = _tree(tmp_path / "checkout", ["b/primenet/seed0", "b/primenet/seed1", "b/vanilla_bc/seed0"])
    old = _tree(tmp_path / "old", ["b/primenet/seed0", "b/vanilla_bc/seed0"])
    assert script["missing_reference_runs"](old, checkout, CONFIG) == ["b/primenet/seed1"]
    assert script["main"]([str(old), str(checkout), CONFIG]) == 1
    assert "b/primenet/seed1" in capsys.readouterr().err
    recent = _tree(
        tmp_path / "recent", ["b/primenet/seed0", "b/primenet/seed1"]
    )  # vanilla_bc is no reference
    assert script["main"]([str(recent), str(checkout), CONFIG]) == 0
    alone = _tree(tmp_path / "alone", [], compare_with=False)
    assert script["main"]([str(alone), str(checkout), CONFIG]) == 0
    steps = _tree(tmp_path / "steps", [], budget="steps")  # compare_with for its table only: no budget read
    assert script["main"]([str(steps), str(checkout), CONFIG]) == 0
