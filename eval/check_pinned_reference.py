"""Refuse a pinned commit whose copy of a sweep's ``compare_with`` results lacks finished runs that this
checkout has (used by ``eval/run_pinned.sh``).

A pinned sweep's runs read their config and its ``compare_with`` results from the commit's own tree, and an
equal-compute budget is the mean training time of the reference method's finished runs there: a commit made
before some of those runs were committed would set the budget from fewer runs than the table shows.

    python eval/check_pinned_reference.py PINNED_TREE CHECKOUT CONFIG
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from lerobot_primenet.bench.config import compose


def finished_runs(root: Path, results: str, methods: list[str]) -> set[str]:
    """``runs/<benchmark>/<method>/seed<k>`` of every finished run (with ``metrics.json``) of ``methods``."""
    runs = Path(root) / results / "runs"
    return {str(p.parent.relative_to(runs)) for m in methods for p in runs.glob(f"*/{m}/seed*/metrics.json")}


def equal_compute(pinned: Path, config: str) -> bool:
    """Whether a method of the pinned tree's sweep ``config`` has an equal-compute budget (each method
    entry composed with the pieces of that tree's ``configs/methods/``)."""
    path = Path(pinned) / config
    methods = json.loads(path.read_text()).get("methods", [])
    return any(compose(m, path.parent / "methods").get("budget") == "equal_compute" for m in methods)


def missing_reference_runs(pinned: Path, checkout: Path, config: str) -> list[str]:
    """The finished ``compare_with`` runs the checkout has and the pinned tree lacks (none without
    ``compare_with`` or without an equal-compute method, whose budget is the only thing a run reads
    there)."""
    reference = json.loads((Path(pinned) / config).read_text()).get("compare_with")
    if not reference or not equal_compute(pinned, config):
        return []
    results, methods = reference["results"], reference["methods"]
    return sorted(finished_runs(checkout, results, methods) - finished_runs(pinned, results, methods))


def main(argv: list[str] | None = None) -> int:
    pinned, checkout, config = (argv if argv is not None else sys.argv[1:])[:3]
    missing = missing_reference_runs(Path(pinned), Path(checkout), config)
    if missing:
        results = json.loads((Path(pinned) / config).read_text())["compare_with"]["results"]
        print(
            f"{config}: the pinned commit's {results} lacks {len(missing)} finished run(s) this checkout has "
            f"({', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''}); runs pinned to it would not see "
            "them: pin a commit made after they were committed.",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
