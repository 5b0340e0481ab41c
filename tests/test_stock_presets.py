"""A stock LeRobot policy in a sweep runs at its LeRobot preset: every setting a sweep changes for it
(its method's overrides and the benchmark's policy flags) is listed with a reason in the method's
``deviations``, and every listed deviation is a real change."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_primenet.bench.config import SweepConfig

REPO = Path(__file__).resolve().parents[1]


def _stock_runs():
    """(sweep file, benchmark, method) of every stock policy a committed sweep config trains."""
    from lerobot.policies import make_policy_config

    import lerobot_primenet  # noqa: F401  (registers the plugin's policy types)

    for path in sorted((REPO / "configs").glob("*.json")):
        cfg = SweepConfig.load(path)
        for method in cfg.methods:
            if type(make_policy_config(method.policy_type)).__module__.startswith("lerobot.policies."):
                for bench in cfg.benchmarks:
                    yield path.stem, bench, method


STOCK_RUNS = list(_stock_runs())


def _plain(value):
    """Tuples as lists, as a sweep's JSON holds them."""
    return json.loads(json.dumps(value))


def test_the_committed_sweeps_train_stock_policies():
    assert {method.policy_type for _, _, method in STOCK_RUNS} >= {"act", "diffusion", "vqbet"}


@pytest.mark.parametrize(
    "sweep, bench, method", STOCK_RUNS, ids=lambda x: x if isinstance(x, str) else x.name
)
def test_a_stock_policy_differs_from_its_preset_only_where_a_deviation_says_why(sweep, bench, method):
    from lerobot.policies import make_policy_config

    preset = make_policy_config(method.policy_type)
    settings = {**bench.policy_overrides, **method.overrides, **bench.method_overrides.get(method.name, {})}
    unknown = [key for key in settings if not hasattr(preset, key)]
    assert not unknown, f"{sweep}: {method.name} sets {unknown}, not settings of {method.policy_type}"
    changed = {key for key, value in settings.items() if _plain(value) != _plain(getattr(preset, key))}
    unexplained = changed - set(method.deviations)
    assert not unexplained, (
        f"{sweep}: {method.name} on {bench.name} changes {sorted(unexplained)} from LeRobot's "
        f"{method.policy_type} preset without a reason in its `deviations`"
    )
    stale = set(method.deviations) - changed
    assert not stale, f"{sweep}: {method.name} lists deviations {sorted(stale)} it does not make"
    assert all(isinstance(why, str) and why for why in method.deviations.values())
