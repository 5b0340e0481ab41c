"""The commit a result records: dirty only where code changed, not where generated results did."""

import subprocess

import pytest

from lerobot_primenet.common.provenance import current_commit


def git(repo, *args):
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True)


@pytest.fixture
def repo(tmp_path):
    git(tmp_path, "init", "-q")
    git(tmp_path, "config", "user.email", "t@example.com")
    git(tmp_path, "config", "user.name", "t")
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "eval" / "results").mkdir(parents=True)
    (tmp_path / "eval" / "results" / "table.md").write_text("old\n")
    git(tmp_path, "add", ".")
    git(tmp_path, "commit", "-q", "-m", "init")
    return tmp_path


def test_clean_tree_gives_the_short_commit(repo):
    head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=repo, capture_output=True, text=True)
    assert current_commit(repo) == head.stdout.strip()


def test_a_regenerated_result_or_an_untracked_run_is_not_dirty(repo):
    (repo / "eval" / "results" / "table.md").write_text("new\n")
    (repo / "eval" / "results" / "run.log").write_text("in flight\n")
    assert not current_commit(repo).endswith("-dirty")


def test_a_code_change_is_dirty_from_any_folder(repo):
    (repo / "code.py").write_text("x = 2\n")
    assert current_commit(repo).endswith("-dirty")
    assert current_commit(repo / "eval").endswith("-dirty")


def test_outside_git_is_empty(tmp_path):
    assert current_commit(tmp_path) == ""
