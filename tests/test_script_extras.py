"""The console scripts' dispatcher (:mod:`lerobot_primenet.cli`): pyproject's scripts and its table agree,
and a script whose extra is missing stops with the one-line error (exit code 2), not a traceback."""

from __future__ import annotations

import importlib
import re
import sys
import tomllib

import pytest
from import_contract import REPO, Declared

from lerobot_primenet import cli

PYPROJECT_SCRIPTS = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]


def test_every_console_script_goes_through_the_table_to_an_existing_function():
    assert sorted(PYPROJECT_SCRIPTS) == sorted(cli.SCRIPTS)
    extras = Declared.from_pyproject().extras
    for name, target in PYPROJECT_SCRIPTS.items():
        module, function = target.split(":")
        assert module == "lerobot_primenet.cli", name
        assert callable(getattr(cli, function)), name
        script = cli.SCRIPTS[name]
        assert script.extra is None or script.extra in extras, name
        assert callable(getattr(importlib.import_module(script.module), script.function)), name


def test_each_table_function_runs_its_own_script(monkeypatch):
    ran = []
    monkeypatch.setattr(cli, "run", ran.append)
    for name, target in PYPROJECT_SCRIPTS.items():
        getattr(cli, target.split(":")[1])()
        assert ran[-1] == name


def test_the_installed_metadata_lists_pyprojects_extras():
    installed = {e: {r.name.lower() for r in reqs} for e, reqs in cli.extra_requirements().items()}
    if not installed:
        pytest.skip("the package is not installed (the scripts read its metadata)")
    assert installed.keys() == Declared.from_pyproject().extras.keys()
    assert "scipy" in installed["train"]


def test_a_missing_extra_stops_the_script_with_one_line_naming_it(monkeypatch, capsys):
    monkeypatch.setattr(cli, "missing_distributions", lambda extra: ["scipy"] if extra == "train" else [])
    with pytest.raises(SystemExit) as stop:
        cli.verdict()
    assert stop.value.code == 2
    assert capsys.readouterr().err == (
        'primenet-verdict needs the "train" extra (missing scipy): pip install "lerobot_policy_primenet[train]"\n'
    )


def fake_script(monkeypatch, tmp_path, source: str, extra: str | None = None) -> None:
    (tmp_path / "fake_script_module.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("fake_script_module", None)
    monkeypatch.setitem(cli.SCRIPTS, "primenet-fake", cli.Script("fake_script_module", "main", extra))


def test_a_run_that_reaches_a_missing_extras_module_names_that_extra(monkeypatch, tmp_path, capsys):
    fake_script(monkeypatch, tmp_path, "def main():\n    import highway_env_gone\n")
    monkeypatch.setattr(cli, "extra_providing", lambda module, preferred: "driving")
    monkeypatch.setattr(cli, "missing_distributions", lambda extra: ["highway-env"])
    with pytest.raises(SystemExit) as stop:
        cli.run("primenet-fake")
    assert stop.value.code == 2
    assert capsys.readouterr().err == (
        'primenet-fake needs the "driving" extra (missing module highway_env_gone): '
        'pip install "lerobot_policy_primenet[driving]"\n'
    )


def test_a_missing_module_that_no_extra_names_keeps_its_traceback(monkeypatch, tmp_path):
    fake_script(monkeypatch, tmp_path, "import not_a_distribution_anywhere\n\ndef main():\n    pass\n")
    with pytest.raises(ModuleNotFoundError, match="not_a_distribution_anywhere"):
        cli.run("primenet-fake")


def test_a_module_is_matched_to_the_extra_that_names_its_distribution():
    if not cli.extra_requirements():
        pytest.skip("the package is not installed (the scripts read its metadata)")
    assert cli.extra_providing("highway_env.road", None) == "driving"
    assert cli.extra_providing("stable_baselines3", None) == "experts"
    assert cli.extra_providing("matplotlib.pyplot", "experts") == "experts"
    assert cli.extra_providing("matplotlib", "train") == "train"
    assert cli.extra_providing("not_a_distribution_anywhere", None) is None


def test_the_readmes_script_table_is_the_dispatchers():
    text = (REPO / "README.md").read_text()
    rows = dict(re.findall(r"^\| `(primenet-[\w-]+)` \| `?([\w-]+)`? \|$", text, flags=re.M))
    assert rows == {name: script.extra or "none" for name, script in cli.SCRIPTS.items()}
