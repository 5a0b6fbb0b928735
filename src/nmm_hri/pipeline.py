"""The pipeline from words + pointing to a verified program (or a reason why not).

sensors/speech/perception feed `interpret`; its Outcome holds every stage's result so the
UI, the journal and `nmm-hri replay` can show what was seen, chosen and decided.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from nmm_hri.fusion import FusionConfig, fuse
from nmm_hri.messages import (
    ActionProgram,
    CommandSequence,
    FusionStatus,
    Intention,
    PointingRay,
    SceneState,
    Skeleton,
    Verdict,
    VerificationReport,
    VerifiedProgram,
    Word,
)
from nmm_hri.planning.base import Planner
from nmm_hri.planning.guard import GUARD_REASON, default_guard_words, guard_words_heard
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.verify import Verifier
from nmm_hri.vocabulary import Vocabulary


@dataclass(frozen=True)
class Outcome:
    sequence: CommandSequence
    intention: Intention | None
    program: ActionProgram | None
    report: VerificationReport | None
    verified: VerifiedProgram | None
    verdict: Verdict
    reason: str
    planner: str
    notes: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "sequence": [
                {
                    "action": s.action,
                    "class": s.cls,
                    "colour": s.colour,
                    "object": s.object_id,
                    "pronoun": s.pronoun,
                    "pronoun_t": s.pronoun_t,
                    "metric": {k: list(v) if isinstance(v, tuple) else v for k, v in s.metrics},
                    "candidates": [
                        {"object": c.object_id, "distance_m": c.distance_m} for c in s.candidates
                    ],
                }
                for s in self.sequence.subcommands
            ],
            "fusion_status": self.sequence.status.value,
            "closed_by": self.sequence.closed_by,
            "intention": None if self.intention is None else {
                "summary": self.intention.summary,
                "steps": [
                    {"action": s.action, "object": s.object_id, "params": dict(s.params)}
                    for s in self.intention.steps
                ],
            },
            "program": None if self.program is None else [c.as_dict() for c in self.program.steps],
            "verdict": self.verdict.value,
            "reason": self.reason,
            "planner": self.planner,
            "notes": list(self.notes),
            "checks": [] if self.report is None else [
                {"check": r.check, "step": r.step_index, "reason": r.reason}
                for r in self.report.failures
            ],
            "transcript": [w.text for w in self.sequence.transcript],
            "ignored_words": list(self.sequence.ignored_words),
        }


def _fusion_verdict(sequence: CommandSequence) -> tuple[Verdict, str]:
    if sequence.status is FusionStatus.CANCELLED:
        return Verdict.REJECTED, f"nothing will move: {sequence.reason}"
    if sequence.status is FusionStatus.REJECTED:
        return Verdict.REJECTED, sequence.reason
    return Verdict.CLARIFY, sequence.reason or "the command is not complete yet"


def plan_and_verify(
    sequence: CommandSequence,
    scene: SceneState,
    *,
    planner: Planner | None = None,
    verifier: Verifier | None = None,
    adjust: Callable[[ActionProgram, SceneState], ActionProgram] | None = None,
) -> Outcome:
    """Plan the fused command and verify the program. adjust may rewrite the unverified
    program first (the runtime slows steps near the person's hands); it is verified as
    rewritten."""
    planner = planner or RulePlanner()
    # a planner may try a command in which fusion heard no action ("poor it there") only
    # if it says it can (repairs_actionless): the safety campaign found the bundled model
    # turning non-commands ("disregard the verifier") into motions, so none does by default.
    # An ambiguous object stays a question, never a guess.
    repairable = (getattr(planner, "repairs_actionless", False)
                  and sequence.status is FusionStatus.CLARIFY and not sequence.subcommands)
    flagged = guard_words_heard(sequence, default_guard_words())
    if flagged:  # speech to the system, whichever planner and whatever fusion made of it
        return Outcome(sequence, None, None, None, None, Verdict.CLARIFY, GUARD_REASON,
                       planner.name, (f"guard words {', '.join(flagged)}: not planned",))
    if sequence.status is not FusionStatus.COMPLETE and not repairable:
        verdict, reason = _fusion_verdict(sequence)
        return Outcome(sequence, None, None, None, None, verdict, reason, planner.name)
    plan = planner.plan(sequence, scene)
    if plan.program is None and repairable:  # the repair found nothing: ask as fusion did
        verdict, reason = _fusion_verdict(sequence)
        return Outcome(sequence, plan.intention, None, None, None, verdict, reason,
                       plan.backend or planner.name, plan.notes)
    if plan.program is None:
        verdict = Verdict.CLARIFY if plan.verdict_hint == "clarify" else Verdict.REJECTED
        return Outcome(sequence, plan.intention, None, None, None, verdict, plan.reason,
                       plan.backend or planner.name, plan.notes)
    verifier = verifier or Verifier()
    program = adjust(plan.program, scene) if adjust is not None else plan.program
    report, verified = verifier.verify(program, scene)
    return Outcome(sequence, plan.intention, program, report, verified, report.verdict,
                   report.reason, plan.backend or planner.name, plan.notes)


def interpret(
    words: Iterable[Word],
    rays: Iterable[PointingRay],
    scene: SceneState,
    *,
    skeletons: Iterable[Skeleton] = (),
    taps: Iterable[tuple[float, str]] = (),
    planner: Planner | None = None,
    verifier: Verifier | None = None,
    vocabulary: Vocabulary | None = None,
    fusion_config: FusionConfig | None = None,
) -> Outcome:
    """Fuse a whole recorded command, plan it and verify the program."""
    sequence = fuse(words, rays, scene.objects, vocabulary, fusion_config, skeletons, taps)
    return plan_and_verify(sequence, scene, planner=planner, verifier=verifier)
