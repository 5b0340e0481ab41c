"""A newcomer's first commands: the README's quick start (record -> lerobot-train -> lerobot-eval), run as
written, on a smaller budget, in an empty folder. The Hub lines are left out (no network here)."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # subprocess runs of the CLIs

README = Path(__file__).resolve().parents[1] / "README.md"
# the quick start's budget flags, shrunk so the test takes seconds
SMALLER = {
    "--steps=20000": "--steps=20",
    "--batch_size=64": "--batch_size=8",
    "--eval.n_episodes=10": "--eval.n_episodes=1",
}


def quick_start_commands() -> list[str]:
    text = README.read_text()
    block = re.search(r"## Quick start\s+```bash\n(.*?)```", text, re.S).group(1)
    commands, current = [], ""
    for line in block.splitlines():
        line = line.split(" #")[0].rstrip() if not line.lstrip().startswith("#") else ""
        if not line:
            continue
        current += " " + line.rstrip("\\").strip()
        if not line.endswith("\\"):
            commands.append(current.strip())
            current = ""
    return [c for c in commands if "<user>" not in c and not c.startswith("primenet-push")]


def test_readme_quick_start_records_trains_and_evaluates(tmp_path):
    commands = quick_start_commands()
    assert [c.split()[0] for c in commands] == ["primenet-record", "lerobot-train", "lerobot-eval"]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for command in commands:
        for big, small in SMALLER.items():
            command = command.replace(big, small)
        if command.startswith("primenet-record"):
            command += " --frames=300"
        if command.startswith("lerobot-train"):
            command += " --num_workers=0"  # 20 steps: starting four loader processes would be most of the run
        done = subprocess.run(shlex.split(command), cwd=tmp_path, env=env, capture_output=True, text=True)
        assert done.returncode == 0, f"{command}\n{done.stderr[-3000:]}"
    assert (tmp_path / "outputs/primenet_hopper/checkpoints/last/pretrained_model/config.json").exists()
