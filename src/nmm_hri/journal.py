"""The session journal: everything the system was asked and did, appended before it acts.

SQLite in WAL mode with synchronous=FULL: once append() returns, the record survives a
kill -9 of the process (and a power cut, as far as the disk honours fsync). Records are
JSON payloads with a kind (utterance, sequence, program, verdict, confirmation, step,
fault, ...) and a session-clock time.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nmm_hri.errors import NmmHriError

APPLICATION_ID = 0x4E4D4D48  # "NMMH": marks the file as ours
SCHEMA_VERSION = 1
SQLITE_MAGIC = b"SQLite format 3\x00"  # the first 16 bytes of every SQLite 3 database


class JournalError(NmmHriError):
    """The journal cannot be opened or written (corrupt, foreign, disk full...)."""


@dataclass(frozen=True)
class JournalRecord:
    id: int
    wall_time: float
    session_t: float | None
    kind: str
    payload: dict[str, Any]


class Journal:
    """Append-only journal. Thread-safe; one writer connection per instance."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        """create=False: open only an existing journal (`journal list` / `export`); a
        missing, empty or foreign file is a JournalError and is never opened by SQLite, so
        never written to."""
        self.path = Path(path)
        self._lock = threading.Lock()
        try:
            if not create:
                self._check_header()
                self._db = sqlite3.connect(self.path, check_same_thread=False,
                                           isolation_level=None)
                self._check()
                return
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fresh = not self.path.exists() or self.path.stat().st_size == 0
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            if fresh:
                self._create()
            self._check()
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
        except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:
            raise JournalError(f"{self.path} is not a readable NMM-HRI journal: {exc}") from None
        except OSError as exc:
            raise JournalError(f"cannot open the journal {self.path}: {exc.strerror}") from None

    def _check_header(self) -> None:
        """The file's first 100 bytes (the SQLite header) say whether it is a journal."""
        if not self.path.is_file():
            raise JournalError(f"no journal at {self.path}")
        with self.path.open("rb") as fh:
            header = fh.read(100)
        if not header:
            raise JournalError(f"{self.path} is empty: not an NMM-HRI journal")
        if not header.startswith(SQLITE_MAGIC) or len(header) < 100:
            raise JournalError(f"{self.path} is not an NMM-HRI journal (not an SQLite file)")
        if int.from_bytes(header[68:72], "big") != APPLICATION_ID:  # PRAGMA application_id
            raise JournalError(f"{self.path} is an SQLite file but not an NMM-HRI journal")

    def _create(self) -> None:
        self._db.execute(f"PRAGMA application_id={APPLICATION_ID}")
        self._db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS records (id INTEGER PRIMARY KEY AUTOINCREMENT, "
            "wall_time REAL NOT NULL, session_t REAL, kind TEXT NOT NULL, payload TEXT NOT NULL)"
        )

    def _check(self) -> None:
        app = self._db.execute("PRAGMA application_id").fetchone()[0]
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        if app != APPLICATION_ID:
            raise JournalError(f"{self.path} is an SQLite file but not an NMM-HRI journal")
        if version != SCHEMA_VERSION:
            raise JournalError(f"{self.path} has journal version {version}; this program "
                               f"reads version {SCHEMA_VERSION}")
        self._db.execute("SELECT count(*) FROM records").fetchone()

    def append(self, kind: str, payload: dict[str, Any], session_t: float | None = None) -> int:
        """Write one record durably; returns its id. Raises JournalError if it cannot."""
        text = json.dumps(payload, default=str, sort_keys=True)
        with self._lock:
            try:
                cur = self._db.execute(
                    "INSERT INTO records (wall_time, session_t, kind, payload) VALUES (?,?,?,?)",
                    (time.time(), session_t, kind, text),
                )
            except sqlite3.Error as exc:
                raise JournalError(f"cannot write to the journal {self.path}: {exc}") from None
        return int(cur.lastrowid or 0)

    def records(self, kind: str | None = None, since_id: int = 0) -> Iterator[JournalRecord]:
        query = "SELECT id, wall_time, session_t, kind, payload FROM records WHERE id > ?"
        params: tuple[Any, ...] = (since_id,)
        if kind is not None:
            query += " AND kind = ?"
            params += (kind,)
        with self._lock:
            try:
                rows = self._db.execute(query + " ORDER BY id", params).fetchall()
            except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:
                raise JournalError(f"cannot read the journal {self.path}: {exc}") from None
        for row in rows:
            try:
                payload = json.loads(row[4])
            except (TypeError, ValueError) as exc:  # NULL, torn or foreign text
                raise JournalError(f"{self.path}: record {row[0]} is damaged: {exc}") from None
            if not isinstance(payload, dict):
                raise JournalError(f"{self.path}: record {row[0]} is damaged: not an object")
            yield JournalRecord(row[0], row[1], row[2], row[3], payload)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def export_jsonl(journal: Journal, out: Path) -> int:
    """Write every record as one JSON line; nothing is written if a record is damaged, and
    never over the journal itself."""
    if out.exists() and out.resolve() == journal.path.resolve():
        raise JournalError(f"the export would overwrite the journal {journal.path}; "
                           "give another --out")
    lines = [json.dumps({"id": rec.id, "wall_time": rec.wall_time,
                         "session_t": rec.session_t, "kind": rec.kind,
                         "payload": rec.payload}) + "\n" for rec in journal.records()]
    with out.open("w", encoding="utf-8") as fh:
        fh.writelines(lines)
    return len(lines)
