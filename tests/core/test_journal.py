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
