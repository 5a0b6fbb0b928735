"""The session check in tests/conftest.py: a test run that rewrites a tracked file fails."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path
from types import ModuleType

import pytest

ROOT_CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"


def _conftest() -> ModuleType:
    spec = importlib.util.spec_from_file_location("nmm_root_conftest", ROOT_CONFTEST)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)


def test_a_rewritten_tracked_file_is_named_and_untracked_files_are_not(tmp_path: Path) -> None:
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    c = _conftest()
    _git(tmp_path, "init", "-q")
    (tmp_path / "docs" / "screenshots").mkdir(parents=True)
    (tmp_path / "docs" / "screenshots" / "a.png").write_bytes(b"one")
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / "s.json").write_text("{}")
    (tmp_path / "src.py").write_text("")
    _git(tmp_path, "add", ".")
    before = c.tracked_digests(tmp_path)
    assert before is not None and set(before) == {"docs/screenshots/a.png", "examples/s.json"}
    (tmp_path / "docs" / "screenshots" / "a.png").write_bytes(b"two")  # rewritten
    (tmp_path / "docs" / "new.png").write_bytes(b"x")  # untracked: not this check's business
    (tmp_path / "src.py").write_text("edited")  # not watched
    after = c.tracked_digests(tmp_path)
    assert c.changed_files(before, after) == ["docs/screenshots/a.png"]
    # `make screenshots` regenerates docs/screenshots on purpose: left out then
    kept = c.tracked_digests(tmp_path, exclude=("docs/screenshots",))
    assert kept is not None and set(kept) == {"examples/s.json"}


def test_outside_a_git_checkout_the_check_is_off(tmp_path: Path) -> None:
    assert _conftest().tracked_digests(tmp_path / "not-a-repo") is None


def test_this_session_recorded_the_tracked_files() -> None:
    c = _conftest()
    digests = c.tracked_digests(c.ROOT)
    if digests is None:
        pytest.skip("not a git checkout")
    assert "docs/screenshots/running.png" in digests
