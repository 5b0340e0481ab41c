"""Replace the Hub's upload API with a local folder, and lay a downloaded repo into an HF cache."""

from __future__ import annotations

import fnmatch
import hashlib
import shutil
from pathlib import Path
from types import SimpleNamespace

import huggingface_hub


def install(hub_dir: Path) -> None:
    def create_repo(self, repo_id, *args, **kwargs):
        (hub_dir / repo_id).mkdir(parents=True, exist_ok=True)
        return SimpleNamespace(repo_id=repo_id, url=f"local://{repo_id}")

    def upload_folder(self, *, repo_id, folder_path, allow_patterns=None, ignore_patterns=None, **kwargs):
        target = hub_dir / repo_id
        target.mkdir(parents=True, exist_ok=True)
        for path in Path(folder_path).rglob("*"):
            rel = str(path.relative_to(folder_path))
            if not path.is_file():
                continue
            if allow_patterns and not any(fnmatch.fnmatch(rel, p) for p in _as_list(allow_patterns)):
                continue
            if ignore_patterns and any(fnmatch.fnmatch(rel, p) for p in _as_list(ignore_patterns)):
                continue
            (target / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target / rel)
        return SimpleNamespace(repo_url=SimpleNamespace(url=f"local://{repo_id}"), oid="local")

    huggingface_hub.HfApi.create_repo = create_repo
    huggingface_hub.HfApi.upload_folder = upload_folder


def _as_list(patterns):
    return [patterns] if isinstance(patterns, str) else list(patterns)


def populate_cache(repo_folder: Path, repo_id: str, cache_dir: Path) -> Path:
    """Lay ``repo_folder`` out as the HF hub cache does after a download of ``repo_id`` (revision main)."""
    commit = hashlib.sha1(repo_id.encode()).hexdigest()
    repo_cache = cache_dir / ("models--" + repo_id.replace("/", "--"))
    snapshot = repo_cache / "snapshots" / commit
    shutil.copytree(repo_folder, snapshot)
    (repo_cache / "refs").mkdir(parents=True, exist_ok=True)
    (repo_cache / "refs" / "main").write_text(commit)
    return snapshot
