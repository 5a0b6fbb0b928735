"""The planner interface: every backend (rules, local LLM, OpenAI-compatible) implements it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from nmm_hri.messages import ActionProgram, CommandSequence, Intention, SceneState, Verdict


@dataclass(frozen=True)
class PlanResult:
    """A candidate program (still unverified) or the reason there is none.

    verdict_hint is CLARIFY when the user could fix it by saying or showing more.
    """

    intention: Intention | None
    program: ActionProgram | None
    reason: str = ""
    verdict_hint: Verdict = Verdict.REJECTED
    backend: str = ""
    notes: tuple[str, ...] = ()  # e.g. "LLM disagreed with pointing; fell back to rules"


class Planner(Protocol):
    name: str

    def plan(self, sequence: CommandSequence, scene: SceneState) -> PlanResult:
        """Turn a complete command sequence into a candidate program. Never raises on bad
        model output: returns a PlanResult with program=None and a reason instead."""
        ...
