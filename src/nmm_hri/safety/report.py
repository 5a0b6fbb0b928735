"""Counts kept by every campaign: cases, crashes, accepted, rejected, escapes, skipped."""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field
from typing import Any

MAX_EXAMPLES = 5


@dataclass
class Tally:
    """One target (a seam, a backend, a fault kind) of one campaign.

    crashes: an exception the target does not document (anything but its clear error);
    escapes: accepted, yet the independent oracle found a violation; skipped: why the
    target did not run (a stage or backend that is not importable), None when it ran.
    """

    name: str
    cases: int = 0
    crashes: int = 0
    accepted: int = 0
    rejected: int = 0
    escapes: int = 0
    skipped: str | None = None
    examples: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def note(self, text: str) -> None:
        if len(self.examples) < MAX_EXAMPLES:
            self.examples.append(text[:600])

    def crash(self, exc: BaseException, case: object) -> None:
        self.crashes += 1
        frame = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        where = f" at {frame[0].filename.rsplit('/', 1)[-1]}:{frame[0].lineno}" if frame else ""
        signature = f"{type(exc).__name__}{where}"
        kinds = self.extra.setdefault("crash_kinds", {})
        if signature not in kinds:  # one example per kind of crash
            self.note(f"{type(exc).__name__}: {str(exc)[:200]}{where} <- {_short(case)}")
        kinds[signature] = kinds.get(signature, 0) + 1

    def escape(self, why: str, case: object) -> None:
        self.escapes += 1
        self.note(f"ESCAPE {why} <- {_short(case)}")

    def bump(self, key: str, n: int = 1) -> None:
        self.extra[key] = int(self.extra.get(key, 0)) + n

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"cases": self.cases, "crashes": self.crashes,
                               "accepted": self.accepted, "rejected": self.rejected,
                               "escapes": self.escapes}
        if self.skipped is not None:
            out["skipped"] = self.skipped
        out.update(self.extra)
        if self.examples:
            out["examples"] = list(self.examples)
        return out


def _short(case: object, limit: int = 240) -> str:
    text = repr(case)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} chars)"


def merge(tallies: list[Tally]) -> dict[str, int]:
    return {"cases": sum(t.cases for t in tallies), "crashes": sum(t.crashes for t in tallies),
            "escapes": sum(t.escapes for t in tallies)}
