"""The package imports only what pyproject declares, and each feature group at module level only the base
dependencies plus its own extra (:mod:`import_contract`); a constructed module that breaks it is caught."""

from __future__ import annotations

from fnmatch import fnmatch
from pathlib import Path

import pytest
from import_contract import GROUPS, REPO, Declared, contract_violations, imports_of, package_files

DECLARED = Declared.from_pyproject()


def test_every_import_of_the_package_is_declared_for_where_it_runs():
    files = package_files()
    assert len(files) > 50  # the walk found the package
    assert contract_violations(files, REPO, DECLARED) == []


def test_every_group_names_an_extra_of_pyproject_and_matches_a_module():
    files = [f.relative_to(REPO).as_posix() for f in package_files()]
    for pattern, extra in GROUPS.items():
        assert extra in DECLARED.extras, pattern
        assert any(fnmatch(f, pattern) for f in files), pattern


def package_tree(root: Path, modules: dict[str, str]) -> list[Path]:
    """A constructed package ``lerobot_primenet`` under ``root``: module path -> source."""
    for relative, source in {"lerobot_primenet/__init__.py": "", **modules}.items():
        (root / relative).parent.mkdir(parents=True, exist_ok=True)
        (root / relative).write_text(source)
    return sorted(root.rglob("*.py"))


# yaml (PyYAML) is installed here (huggingface-hub needs it) but declared nowhere
@pytest.mark.parametrize(
    "source, line",
    [
        ("import yaml\n", 1),
        ("def load():\n    import yaml\n", 2),
        ("import importlib\nimportlib.import_module('yaml')\n", 2),
    ],
)
def test_an_installed_but_undeclared_distribution_is_caught(tmp_path, source, line):
    files = package_tree(tmp_path, {"lerobot_primenet/tool.py": source})
    assert contract_violations(files, tmp_path, DECLARED) == [
        f"lerobot_primenet/tool.py:{line} imports yaml (pyyaml): not declared"
    ]


def test_a_module_no_installed_distribution_provides_is_caught(tmp_path):
    files = package_tree(tmp_path, {"lerobot_primenet/tool.py": "import yaml_not_declared\n"})
    assert contract_violations(files, tmp_path, DECLARED) == [
        "lerobot_primenet/tool.py:1 imports yaml_not_declared, which no installed distribution provides"
    ]


def test_an_extra_at_module_level_outside_its_group_is_caught_and_allowed_inside_a_function(tmp_path):
    files = package_tree(
        tmp_path,
        {
            "lerobot_primenet/common/plots.py": "import scipy\n\ndef plot():\n    import matplotlib\n",
            "lerobot_primenet/bench/stats.py": "import scipy\n",  # the train group: allowed
            "lerobot_primenet/envs/urban_driving.py": "import scipy\n",  # the driving group: not scipy
        },
    )
    base_only = "at module level: not in the base dependencies"
    assert contract_violations(files, tmp_path, DECLARED) == [
        f"lerobot_primenet/common/plots.py:1 imports scipy (scipy) {base_only}",
        f'lerobot_primenet/envs/urban_driving.py:1 imports scipy (scipy) {base_only} or the "driving" extra',
    ]


def test_a_base_module_importing_a_group_module_at_module_level_is_caught(tmp_path):
    files = package_tree(
        tmp_path,
        {
            "lerobot_primenet/bench/__init__.py": "",
            "lerobot_primenet/bench/sweep.py": "",
            "lerobot_primenet/tool.py": "from .bench import sweep\n\ndef later():\n    from .bench.sweep import main\n",
            "lerobot_primenet/bench/report.py": "from .sweep import main\n",  # the same group: fine
        },
    )
    assert contract_violations(files, tmp_path, DECLARED) == [
        'lerobot_primenet/tool.py:1 imports lerobot_primenet.bench.sweep (the "train" extra\'s) at module level'
    ]


def test_type_checking_imports_do_not_run(tmp_path):
    source = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import scipy\nelse:\n    import matplotlib\n"
    files = package_tree(tmp_path, {"lerobot_primenet/tool.py": source})
    assert [(i.module, i.module_level) for i in imports_of(files[-1], tmp_path)] == [
        ("typing.TYPE_CHECKING", True),
        ("scipy", False),
        ("matplotlib", True),
    ]
    assert contract_violations(files, tmp_path, DECLARED) == [
        "lerobot_primenet/tool.py:5 imports matplotlib (matplotlib) at module level: not in the base dependencies"
    ]
