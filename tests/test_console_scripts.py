"""Every console script of the distribution is installed and answers ``--help`` (draccus)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # subprocess start-ups

SCRIPTS = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"][
    "scripts"
]


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_console_script_is_installed_and_answers_help(name):
    executable = shutil.which(name, path=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    if executable is None and not os.environ.get("PRIMENET_EXPECT_INSTALLED"):
        pytest.skip(f"{name} is not installed (pip install . puts it beside the interpreter)")
    assert executable is not None, f"{name} is not on PATH beside {sys.executable}"
    done = subprocess.run(
        [executable, "--help"], capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "--config_path" in done.stdout
