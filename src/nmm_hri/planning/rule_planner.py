"""The `rules` planner backend: the rule compiler behind the Planner interface."""

from __future__ import annotations

from nmm_hri.messages import CommandSequence, SceneState, Verdict
from nmm_hri.planning.base import PlanResult
from nmm_hri.planning.guard import GUARD_REASON, default_guard_words, guard_words_heard
from nmm_hri.planning.intention import intention_from_sequence
from nmm_hri.planning.rules import CompileError, compile_intention
from nmm_hri.vocabulary import Vocabulary, default_vocabulary


class RulePlanner:
    name = "rules"

    def __init__(self, vocabulary: Vocabulary | None = None) -> None:
        self.vocab = vocabulary or default_vocabulary()
        self.guard_words = default_guard_words()

    def plan(self, sequence: CommandSequence, scene: SceneState) -> PlanResult:
        flagged = guard_words_heard(sequence, self.guard_words)
        if flagged:
            return PlanResult(None, None, GUARD_REASON, Verdict.CLARIFY, self.name,
                              (f"guard words {', '.join(flagged)}: not planned",))
        intention = intention_from_sequence(sequence)
        try:
            program = compile_intention(intention, scene, self.vocab)
        except CompileError as exc:
            return PlanResult(intention, None, str(exc), Verdict.REJECTED, self.name)
        return PlanResult(intention, program, "", Verdict.OK, self.name)
