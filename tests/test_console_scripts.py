"""Every console script of the distribution is installed and answers ``--help`` (draccus): each entry point
in this process, and one installed script in a fresh process."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

SCRIPTS = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"][
    "scripts"
]


def installed(name: str) -> str:
    executable = shutil.which(name, path=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    if executable is None and not os.environ.get("PRIMENET_EXPECT_INSTALLED"):
        pytest.skip(f"{name} is not installed (pip install . puts it beside the interpreter)")
    assert executable is not None, f"{name} is not on PATH beside {sys.executable}"
    return executable


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_console_script_is_installed_and_its_entry_point_answers_help(name, monkeypatch, capsys):
    installed(name)
    module, function = SCRIPTS[name].split(":")
    entry = getattr(importlib.import_module(module), function)
    monkeypatch.setattr(sys, "argv", [name, "--help"])
    with pytest.raises(SystemExit) as stop:
        entry()
    assert stop.value.code in (0, None)
    assert "--config_path" in capsys.readouterr().out


@pytest.mark.slow  # a subprocess start-up
def test_an_installed_console_script_runs_in_a_fresh_process():
    done = subprocess.run(
        [installed("primenet-bench"), "--help"],
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "--config_path" in done.stdout
