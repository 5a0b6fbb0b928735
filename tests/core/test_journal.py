import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nmm_hri.journal import Journal, JournalError

WRITER = """
import sys
from nmm_hri.journal import Journal
j = Journal(sys.argv[1])
i = 0
while True:
    rid = j.append("step", {"i": i, "pad": "x" * 200}, session_t=i * 0.01)
    print(rid, flush=True)  # acknowledged only after append returned
    i += 1
"""


def test_append_and_read_back(tmp_path: Path) -> None:
    with Journal(tmp_path / "j.db") as j:
        a = j.append("utterance", {"text": "pick this cup"}, 1.0)
        b = j.append("verdict", {"verdict": "ok"}, 1.5)
        assert [r.id for r in j.records()] == [a, b]
        assert [r.payload for r in j.records(kind="verdict")] == [{"verdict": "ok"}]


@pytest.mark.parametrize("trial", range(8))
def test_kill_9_loses_nothing_acknowledged(tmp_path: Path, trial: int) -> None:
    path = tmp_path / "j.db"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE,
                            text=True)
    acked: list[int] = []
    deadline = time.time() + 0.3 + 0.1 * trial
    assert proc.stdout is not None
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line:
            acked.append(int(line))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert acked, "the writer acknowledged nothing"
    with Journal(path) as j:
        stored = {r.id for r in j.records()}
    assert set(acked) <= stored


def test_corrupt_and_foreign_files_are_clear_errors(tmp_path: Path) -> None:
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"this is not a database at all" * 100)
    with pytest.raises(JournalError, match="not a readable"):
        Journal(junk)
    foreign = tmp_path / "foreign.db"
    db = sqlite3.connect(foreign)
    db.execute("CREATE TABLE t (x)")
    db.commit()
    db.close()
    with pytest.raises(JournalError, match="not an NMM-HRI journal"):
        Journal(foreign)


def test_journal_cli_lists_and_exports(tmp_path: Path) -> None:
    path = tmp_path / "j.db"
    with Journal(path) as j:
        j.append("utterance", {"text": "home"}, 0.5)
    out = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "journal", "list", str(path)],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "utterance" in out.stdout and "home" in out.stdout
    exp = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "journal", "export", str(path),
                          "--out", str(tmp_path / "j.jsonl")], capture_output=True, text=True)
    assert exp.returncode == 0 and (tmp_path / "j.jsonl").read_text().count("\n") == 1


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args], capture_output=True,
                          text=True, timeout=120)


def _foreign_sqlite(path: Path) -> None:
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE t (x)")
    db.commit()
    db.close()


@pytest.mark.parametrize("kind", ["empty", "text", "foreign_sqlite"])
@pytest.mark.parametrize("action", ["export", "list"])
def test_a_file_that_is_not_a_journal_is_refused_and_left_as_it_was(
        tmp_path: Path, kind: str, action: str) -> None:
    path = tmp_path / "notes.txt"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "text":
        path.write_text("shopping: milk, cups\n")
    else:
        _foreign_sqlite(path)
    before, mtime = path.read_bytes(), path.stat().st_mtime_ns
    proc = _cli("journal", action, str(path), "--out", str(tmp_path / "out.jsonl"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "not an NMM-HRI journal" in proc.stderr, proc.stderr
    assert path.read_bytes() == before and path.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]  # nothing beside it


def test_opening_without_create_never_creates_a_journal(tmp_path: Path) -> None:
    with pytest.raises(JournalError, match="no journal at"):
        Journal(tmp_path / "missing.db", create=False)
    assert not (tmp_path / "missing.db").exists()
    empty = tmp_path / "empty.db"
    empty.touch()
    with pytest.raises(JournalError, match="is empty"):
        Journal(empty, create=False)
    assert empty.stat().st_size == 0


def test_export_refuses_to_overwrite_the_journal_itself(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"  # a journal whose name ends like its export
    with Journal(path) as j:
        j.append("utterance", {"text": "home"}, 0.5)
    before = path.read_bytes()
    proc = _cli("journal", "export", str(path))  # the default --out is the same file
    assert proc.returncode == 2 and "would overwrite the journal" in proc.stderr, proc.stderr
    assert path.read_bytes() == before
    with Journal(path, create=False) as j:
        assert [r.payload for r in j.records()] == [{"text": "home"}]
