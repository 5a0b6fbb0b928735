"""The page's one source of truth: what the web page shows now, built by the world thread.

Every `state` message carries a `view`: the phase of the interaction and everything the
simple view renders in plain words (what was heard and understood, the question and its
choices, the steps and which one runs), and the technical view (sequence, candidates and
their distances, program, checks, times) apart. The page draws only from the latest view,
so nothing of an earlier command stays on screen and a page opened later shows the present.

Phases: idle, listening, heard, question, confirm, moving, done, stopped, refused, failed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from nmm_hri.messages import SceneState

PHASES = ("idle", "listening", "heard", "question", "confirm", "moving", "done", "stopped",
          "refused", "failed")
TITLES = {"idle": "Ready", "listening": "Listening", "heard": "I heard you",
          "question": "Question", "confirm": "Go ahead?", "moving": "Moving",
          "done": "Done", "stopped": "Stopped", "refused": "I will not do this",
          "failed": "It did not work"}


@dataclass
class PageView:
    """The present, as the page shows it (mutated by the world thread only)."""

    phase: str = "idle"
    headline: str = ""
    heard: str = ""
    understood: str = ""
    verdict: str = ""
    question: dict[str, Any] | None = None
    steps: list[dict[str, str]] = field(default_factory=list)
    step: int = 0  # the step running now, from 1; 0: none
    notice: str = ""
    command: int = 0  # how many commands were begun (a new one clears the last one's view)
    at: float = field(default_factory=time.time)  # when this phase began (epoch seconds)
    tech: dict[str, Any] = field(default_factory=dict)

    def new_command(self) -> None:
        """A new command begins: nothing of the last one is kept."""
        self.command += 1
        self.heard = self.understood = self.verdict = self.notice = ""
        self.question = None
        self.steps = []
        self.step = 0
        self.tech = {}

    def enter(self, phase: str, headline: str) -> None:
        if phase not in PHASES:
            raise ValueError(f"unknown phase {phase!r}")
        if phase != self.phase:
            self.at = time.time()
        self.phase = phase
        self.headline = headline
        self.notice = ""

    def to_json(self, selected: Sequence[str] = ()) -> dict[str, Any]:
        n = len(self.steps)
        return {"phase": self.phase, "title": TITLES[self.phase], "headline": self.headline,
                "heard": self.heard, "understood": self.understood, "verdict": self.verdict,
                "question": self.question, "steps": [dict(s) for s in self.steps],
                "step": self.step, "of": n, "selected": list(selected),
                "notice": self.notice, "command": self.command, "at": round(self.at, 3),
                "now": round(time.time(), 3), "tech": self.tech}


def step_status(index: int, running: int) -> str:
    """'done', 'running' or 'pending' for step `index` (0-based) while step `running` runs."""
    return "done" if index < running else ("running" if index == running else "pending")


def technical(outcome_json: Mapping[str, Any], transcript: Sequence[Mapping[str, Any]],
              program_words: Sequence[str]) -> dict[str, Any]:
    """The researchers' view of a fused and checked command: the paper's notation, ids,
    distances and times (shown only when the technical view is open)."""
    words = []
    for w in transcript:
        text = f"{w['text']} @{float(w['t_start']):.2f}s"
        if w.get("pronoun"):
            text += f" -> {w.get('object') or '?'}"
        words.append(text)
    sequence = []
    for i, s in enumerate(outcome_json.get("sequence", [])):
        t = f"C{i + 1}: {s['action']}"
        if s.get("object"):
            t += f" {s['object']}"
        elif s.get("class"):
            t += f" {(s.get('colour') or '') + ' ' if s.get('colour') else ''}{s['class']}?"
        if s.get("pronoun"):
            t += f"  ['{s['pronoun']}' at {float(s['pronoun_t']):.2f} s]"
        for k, v in (s.get("metric") or {}).items():
            t += f"  {k}={v}"
        if s.get("candidates"):
            t += "  candidates: " + ", ".join(
                f"{c['object']} (d = {float(c['distance_m']):.3f} m)" if c.get("distance_m")
                is not None else str(c["object"]) for c in s["candidates"])
        sequence.append(t)
    verdict = str(outcome_json.get("verdict", ""))
    sequence.append(f"omega ({'complete' if verdict == 'ok' else verdict})")
    program = []
    for i, step in enumerate(outcome_json.get("program") or []):  # shown as a numbered list
        args = ", ".join(f"{k}={v}" for k, v in step.items() if k != "skill")
        said = program_words[i] if i < len(program_words) else ""
        program.append(f"{step.get('skill')}({args})  = {said}")
    return {"transcript": words, "sequence": sequence, "program": program,
            "verdict": verdict, "reason": str(outcome_json.get("reason", "")),
            "checks": [f"{c['check']} (step {c['step']}): {c['reason']}"
                       for c in outcome_json.get("checks") or []],
            "planner": str(outcome_json.get("planner", "")),
            "intention": (outcome_json.get("intention") or {}).get("summary", ""),
            "timings": []}


def object_list(scene: SceneState | None) -> list[dict[str, str]]:
    """The objects beside the camera view: id (for the tap), name, colour (the swatch)."""
    from nmm_hri.ui.words import short_name

    if scene is None:
        return []
    return [{"id": o.id, "name": short_name(o.id, scene), "colour": o.colour}
            for o in scene.objects]
