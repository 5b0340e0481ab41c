"""Copy committed result tables into README.md, so its numbers always come from eval/results/.

README.md marks each generated block as

    <!-- results: toy_regression/table.md -->
    ...generated...
    <!-- /results -->

and this script replaces every block's body with the named file under eval/results/.
``python eval/update_readme.py --check`` exits 1 when the README is out of date (the tests run it).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- results: (?P<name>[^ ]+) -->\n)(?P<body>.*?)(<!-- /results -->)", re.S)


def render(readme: str, results: Path) -> str:
    def replace(match: re.Match) -> str:
        source = results / match.group("name")
        if not source.exists():
            raise FileNotFoundError(f"README block names {source}, which does not exist.")
        return match.group(1) + source.read_text().rstrip() + "\n" + match.group(4)

    return BLOCK.sub(replace, readme)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--check", action="store_true", help="only report whether README.md is up to date")
    args = parser.parse_args(argv)
    readme_path = ROOT / "README.md"
    current = readme_path.read_text()
    updated = render(current, ROOT / "eval" / "results")
    if args.check:
        if updated != current:
            print("README.md is out of date: run python eval/update_readme.py")
            return 1
        return 0
    readme_path.write_text(updated)
    return 0


if __name__ == "__main__":
    sys.exit(main())
