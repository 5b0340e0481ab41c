"""The install contract in fresh venvs: for each extra combination the README names, a venv with the
project's wheel and only those extras runs every console script's ``--help`` (a script whose extra is
missing stops with the one-line error naming it) and imports every module its extras allow.

Only ``make test-install`` runs these (marker ``install``): each venv is an install of torch and lerobot.
The venvs are made with uv, hardlinked from its cache, with pip's configured indexes and constraints.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from import_contract import REPO, group_of, module_name, package_files

from lerobot_primenet import cli

pytestmark = pytest.mark.install

# the combinations the README's install section names ("" = the base install)
COMBINATIONS = ("", "train", "train,driving", "experts")

# pip's settings -> uv's flags (uv does not read pip's configuration)
PIP_TO_UV = {
    "index-url": "--index-url",
    "extra-index-url": "--extra-index-url",
    "find-links": "--find-links",
    "constraint": "--constraint",
}


def uv() -> str:
    found = shutil.which("uv", path=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    if found is None:
        pytest.fail('uv is not installed: pip install ".[test]"')
    return found


def pip_settings_as_uv_flags() -> list[str]:
    """The package sources and constraints pip is configured with here, as uv flags."""
    listed = subprocess.run(
        [sys.executable, "-m", "pip", "config", "list"], capture_output=True, text=True, check=True
    ).stdout
    flags = []
    for line in listed.splitlines():
        key, _, value = line.partition("=")
        option = PIP_TO_UV.get(key.rpartition(".")[2])
        if option:
            flags += [f for v in value.strip("'\"").split() for f in (option, v)]
    if any(f in flags for f in ("--extra-index-url", "--find-links")):
        flags += ["--index-strategy", "unsafe-best-match"]  # pip's rule: the best version of all sources
    return flags


@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [uv(), "build", "--wheel", "--out-dir", str(out), str(REPO)], check=True, capture_output=True
    )
    (built,) = out.glob("*.whl")
    return built


def fresh_venv(where: Path, wheel: Path, extras: str) -> Path:
    """A venv at ``where`` with the wheel and ``extras`` only; returns its bin folder."""
    subprocess.run([uv(), "venv", "--python", sys.executable, str(where)], check=True, capture_output=True)
    python = where / "bin" / "python"
    target = f"{wheel}[{extras}]" if extras else str(wheel)
    done = subprocess.run(
        [uv(), "pip", "install", "--python", str(python), *pip_settings_as_uv_flags(), target],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return where / "bin"


def expected_failure(name: str, extra: str, stderr: str) -> bool:
    first = f'{name} needs the "{extra}" extra (missing '
    last = f'): pip install "{cli.DISTRIBUTION}[{extra}]"'
    lines = stderr.strip().splitlines()
    return len(lines) == 1 and lines[0].startswith(first) and lines[0].endswith(last)


def importable_modules(extras: set[str]) -> list[str]:
    """The package's modules whose feature group is the base install's or one of ``extras``."""
    root = REPO
    return [
        module_name(path, root)
        for path in package_files(root)
        if group_of(path, root) in {None, *extras} and path.name != "__main__.py"
    ]


@pytest.mark.parametrize("extras", COMBINATIONS, ids=lambda e: e or "base")
def test_each_script_answers_help_or_names_its_missing_extra(extras, wheel, tmp_path):
    bin_dir = fresh_venv(tmp_path / "venv", wheel, extras)
    chosen = set(filter(None, extras.split(",")))
    environment = {**os.environ, "HF_HUB_OFFLINE": "1", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    for name, script in cli.SCRIPTS.items():
        done = subprocess.run(
            [str(bin_dir / name), "--help"], capture_output=True, text=True, env=environment
        )
        if script.extra is None or script.extra in chosen:
            assert done.returncode == 0 and "--config_path" in done.stdout, (name, done.stderr[-3000:])
        else:
            assert done.returncode == 2 and expected_failure(name, script.extra, done.stderr), (
                name,
                done.returncode,
                done.stderr[-3000:],
            )
    # every module the installed extras allow imports, and LeRobot's plugin discovery finds the policies
    smoke = (
        "import importlib, json, sys\n"
        "for name in json.loads(sys.argv[1]):\n"
        "    importlib.import_module(name)\n"
        "from lerobot.configs.policies import PreTrainedConfig\n"
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "register_third_party_plugins()\n"
        "assert 'primenet' in PreTrainedConfig.get_known_choices()\n"
    )
    modules = importable_modules(chosen)
    done = subprocess.run(
        [str(bin_dir / "python"), "-c", smoke, json.dumps(modules)],
        capture_output=True,
        text=True,
        env=environment,
        cwd=tmp_path,  # not the repository: the installed package, not the source tree
    )
    assert done.returncode == 0, done.stderr[-3000:]
