"""The console scripts: which module and function each one runs, and which extra it needs.

pyproject's ``[project.scripts]`` points every script at a function here. A script whose extra is not
installed stops with one line that names the extra to install (exit code 2) instead of a traceback from
deep inside an import; so does a run that reaches a module of an extra that is not installed (e.g.
``primenet-record --env.type=urban_driving`` without ``driving``). ``python -m <module>`` runs the same
function without these checks.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import sys
from typing import NamedTuple, NoReturn

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

DISTRIBUTION = "lerobot_policy_primenet"


class Script(NamedTuple):
    module: str
    function: str
    extra: str | None  # the extra it needs on top of the base dependencies (None: those suffice)


SCRIPTS: dict[str, Script] = {
    "primenet-record": Script("lerobot_primenet.datasets.__main__", "main", None),
    "primenet-train-fast": Script("lerobot_primenet.fast_train", "cli", "train"),
    "primenet-dagger": Script("lerobot_primenet.dagger", "main", "train"),
    "primenet-train-expert": Script("lerobot_primenet.experts.train", "main", "experts"),
    "primenet-evaluate": Script("lerobot_primenet.bench.evaluate", "main", "train"),
    "primenet-diagnose": Script("lerobot_primenet.diagnostics", "main", None),
    "primenet-bench": Script("lerobot_primenet.bench.sweep", "main", "train"),
    "primenet-verdict": Script("lerobot_primenet.bench.verdict", "main", "train"),
    "primenet-push": Script("lerobot_primenet.hub.push", "main", None),
}


def extra_requirements() -> dict[str, list[Requirement]]:
    """Extra -> its requirements, from the installed distribution's metadata (pyproject's
    ``optional-dependencies``); empty when the package runs from a source tree that is not installed."""
    try:
        metadata = importlib.metadata.metadata(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return {}
    requirements = [Requirement(line) for line in metadata.get_all("Requires-Dist") or []]
    return {
        extra: [r for r in requirements if r.marker is not None and r.marker.evaluate({"extra": extra})]
        for extra in metadata.get_all("Provides-Extra") or []
    }


def requirements_of_extras(distribution: str, extras: set[str]) -> list[Requirement]:
    """What the installed ``distribution``'s ``extras`` require (``lerobot[training]`` -> accelerate,
    wandb, ...)."""
    lines = importlib.metadata.distribution(distribution).requires or []
    return [
        r
        for r in map(Requirement, lines)
        if r.marker is not None and any(r.marker.evaluate({"extra": e}) for e in extras)
    ]


def missing_distributions(extra: str) -> list[str]:
    """The distributions ``extra`` requires that are not installed: its own requirements and, one level
    down, those of the extras it asks of them (``lerobot[training]``)."""
    missing = []
    for requirement in extra_requirements().get(extra, []):
        try:
            importlib.metadata.distribution(requirement.name)
        except importlib.metadata.PackageNotFoundError:
            missing.append(requirement.name)
            continue
        for inner in requirements_of_extras(requirement.name, requirement.extras):
            try:
                importlib.metadata.distribution(inner.name)
            except importlib.metadata.PackageNotFoundError:
                missing.append(
                    f"{inner.name} (of {requirement.name}[{','.join(sorted(requirement.extras))}])"
                )
    return missing


def extra_providing(module: str | None, preferred: str | None) -> str | None:
    """The extra one of whose requirements is named like the top-level ``module`` (``highway_env`` ->
    ``highway-env``), ``preferred`` first; None when no extra names it."""
    if not module:
        return None
    wanted = canonicalize_name(module.split(".")[0])
    extras = extra_requirements()
    for extra in sorted(extras, key=lambda e: e != preferred):
        if any(canonicalize_name(r.name) == wanted for r in extras[extra]):
            return extra
    return None


def stop(script: str, extra: str, missing: str) -> NoReturn:
    print(
        f'{script} needs the "{extra}" extra (missing {missing}): pip install "{DISTRIBUTION}[{extra}]"',
        file=sys.stderr,
    )
    raise SystemExit(2)


def run(name: str):
    """Run the script ``name`` of :data:`SCRIPTS` once its extra is there."""
    script = SCRIPTS[name]
    # LeRobot's policy factory imports diffusers, which imports JAX and Flax wherever they are installed
    # (beside sbx); no script uses diffusers' Flax models, and they cost seconds of every start-up.
    os.environ.setdefault("USE_FLAX", "0")
    if script.extra is not None and (missing := missing_distributions(script.extra)):
        stop(name, script.extra, ", ".join(missing))
    try:
        return getattr(importlib.import_module(script.module), script.function)()
    except ModuleNotFoundError as error:
        extra = extra_providing(error.name, script.extra)
        if extra is None or not missing_distributions(extra):
            raise
        stop(name, extra, f"module {error.name}")


def record():
    return run("primenet-record")


def train_fast():
    return run("primenet-train-fast")


def dagger():
    return run("primenet-dagger")


def train_expert():
    return run("primenet-train-expert")


def evaluate():
    return run("primenet-evaluate")


def diagnose():
    return run("primenet-diagnose")


def bench():
    return run("primenet-bench")


def verdict():
    return run("primenet-verdict")


def push():
    return run("primenet-push")
