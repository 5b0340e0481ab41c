"""Where a committed result came from: the command, the git commit and the date."""

from __future__ import annotations

import subprocess
import sys
import time


def provenance(command: str, argv: list[str] | None = None) -> dict:
    """``command`` plus the script's arguments (``argv``, or the process's own when None), the short
    commit of the working tree and today's date."""
    args = sys.argv[1:] if argv is None else argv
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    return {"command": " ".join([command, *args]), "commit": commit, "date": time.strftime("%Y-%m-%d")}
