"""What the package imports against what pyproject declares.

Every third-party module imported anywhere in the package must come from a distribution named in
pyproject's ``dependencies`` or in one of its extras. At module level (what runs on import) a module may
use only the base dependencies, plus the extra of its feature group (:data:`GROUPS`), and may import the
package's modules of no other group: so the plugin imports with the base install alone, and each feature
with its extra. Imports inside functions run only when the feature is used and may name any extra.
"""

from __future__ import annotations

import ast
import importlib.metadata
import sys
import tomllib
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
PACKAGE_NAMES = frozenset({"lerobot_primenet", "lerobot_policy_primenet"})

# feature group -> the extra its modules may import at module level (paths relative to the repo, fnmatch)
GROUPS: dict[str, str] = {
    "lerobot_primenet/bench/*.py": "train",
    "lerobot_primenet/experts/train.py": "experts",
    "lerobot_primenet/experts/driving.py": "driving",
    "lerobot_primenet/envs/urban_driving.py": "driving",
    "lerobot_primenet/envs/urban_corridor.py": "driving",
    "lerobot_primenet/envs/metaworld_small.py": "metaworld",
}


@dataclass(frozen=True)
class Declared:
    """Canonical distribution names: the base dependencies and each extra's."""

    base: frozenset[str]
    extras: dict[str, frozenset[str]] = field(default_factory=dict)

    @classmethod
    def from_pyproject(cls, path: Path = REPO / "pyproject.toml") -> Declared:
        project = tomllib.loads(path.read_text())["project"]

        def names(requirements):
            return frozenset(canonicalize_name(Requirement(r).name) for r in requirements)

        extras = project.get("optional-dependencies", {})
        return cls(names(project.get("dependencies", [])), {e: names(r) for e, r in extras.items()})

    def everything(self) -> frozenset[str]:
        return self.base.union(*self.extras.values())


@dataclass(frozen=True)
class Import:
    path: Path
    line: int
    module: str  # the full dotted name
    module_level: bool  # runs on import (not inside a function)


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, root: Path) -> list[Import]:
    """Every import statement of ``path`` (and ``importlib.import_module`` / ``__import__`` of a literal),
    relative ones resolved against the module's package."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[Import] = []

    def add(node: ast.AST, module: str, module_level: bool) -> None:
        found.append(Import(path, node.lineno, module, module_level))

    def visit(node: ast.AST, module_level: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                for alias in child.names:
                    add(child, alias.name, module_level)
            elif isinstance(child, ast.ImportFrom):
                target = child.module or ""
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - child.level + 1]
                    target = ".".join([*base, *([child.module] if child.module else [])])
                for alias in child.names:  # a name, or a module (`from . import x`)
                    add(child, f"{target}.{alias.name}", module_level)
            elif (
                isinstance(child, ast.Call)
                and child.args
                and isinstance(child.args[0], ast.Constant)
                and isinstance(child.args[0].value, str)
                and (
                    (isinstance(child.func, ast.Name) and child.func.id == "__import__")
                    or (isinstance(child.func, ast.Attribute) and child.func.attr == "import_module")
                )
            ):
                add(child, child.args[0].value, module_level)
            if isinstance(child, ast.If) and ast.unparse(child.test).endswith("TYPE_CHECKING"):
                for statement in child.body:  # never runs
                    visit(ast.Module(body=[statement], type_ignores=[]), False)
                for statement in child.orelse:
                    visit(ast.Module(body=[statement], type_ignores=[]), module_level)
                continue
            inner = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            visit(child, module_level and not inner)  # a function's body runs when it is called

    visit(ast.parse(path.read_text(), filename=str(path)), True)
    return found


def group_of(path: Path, root: Path) -> str | None:
    relative = path.relative_to(root).as_posix()
    return next((extra for pattern, extra in GROUPS.items() if fnmatch(relative, pattern)), None)


def package_files(root: Path = REPO) -> list[Path]:
    return sorted([*(root / "lerobot_primenet").rglob("*.py"), root / "lerobot_policy_primenet.py"])


def contract_violations(
    files: list[Path],
    root: Path,
    declared: Declared,
    distributions: dict[str, list[str]] | None = None,
) -> list[str]:
    """One line per import of ``files`` (under ``root``) that breaks the contract; ``distributions`` maps
    a top-level module to the distributions that provide it (default: what is installed here)."""
    distributions = importlib.metadata.packages_distributions() if distributions is None else distributions
    own_modules = {module_name(f, root): f for f in files}
    problems = []
    for path in files:
        group = group_of(path, root)
        allowed_here = declared.base | declared.extras.get(group, frozenset())
        where = f"{path.relative_to(root).as_posix()}:"
        for imp in imports_of(path, root):
            top = imp.module.partition(".")[0]
            if top in PACKAGE_NAMES:
                # the package's own module (or, for `from pkg.mod import name`, the module it is in)
                target = imp.module if imp.module in own_modules else imp.module.rpartition(".")[0]
                other = group_of(own_modules[target], root) if target in own_modules else None
                if imp.module_level and other not in (None, group):
                    problems.append(
                        f'{where}{imp.line} imports {target} (the "{other}" extra\'s) at module level'
                    )
                continue
            if top in sys.stdlib_module_names:
                continue
            dists = {canonicalize_name(d) for d in distributions.get(top, [])}
            if not dists:
                problems.append(f"{where}{imp.line} imports {top}, which no installed distribution provides")
            elif not dists & declared.everything():
                problems.append(f"{where}{imp.line} imports {top} ({', '.join(sorted(dists))}): not declared")
            elif imp.module_level and not dists & allowed_here:
                scope = "the base dependencies" + (f' or the "{group}" extra' if group else "")
                problems.append(
                    f"{where}{imp.line} imports {top} ({', '.join(sorted(dists))}) at module level: not in {scope}"
                )
    return list(dict.fromkeys(problems))  # `from x import a, b` is one problem, not two
