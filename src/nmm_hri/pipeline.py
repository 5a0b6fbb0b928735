"""The pipeline from words + pointing to a verified program (or a reason why not).

sensors/speech/perception feed `interpret`; its Outcome holds every stage's result so the
UI, the journal and `nmm-hri replay` can show what was seen, chosen and decided.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from nmm_hri.fusion import CommandFuser, FusionConfig, fuse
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
    Word,
)
from nmm_hri.planning.base import Planner
from nmm_hri.planning.guard import GUARD_REASON, default_guard_words, guard_words_heard
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.verify import Verifier
from nmm_hri.verify.verified import VerifiedProgram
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
    # a verified program that rests on a command word the recogniser was unsure of: the
    # question to ask before it runs ("Did you say 'pour' ... 'green bowl'?"); None: sure
    read_back: str | None = None
    # (t, object) of taps no pronoun took (see unused_taps)
    ignored_taps: tuple[tuple[float, str], ...] = ()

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
            "read_back": self.read_back,
            "planner": self.planner,
            "notes": list(self.notes),
            "checks": [] if self.report is None else [
                {"check": r.check, "step": r.step_index, "reason": r.reason}
                for r in self.report.failures
            ],
            "transcript": [w.text for w in self.sequence.transcript],
            "ignored_words": list(self.sequence.ignored_words),
            "ignored_taps": [{"t": t, "object": o} for t, o in self.ignored_taps],
        }


# Recognised command words below this confidence (each word's own mean token probability,
# WhisperBackend.word_confidence) are read back before the program runs. Chosen on
# `bench voices --part tune` (12 items a voice, 264 runs, 11 voices): a heard keyword at
# 0.4-0.6 was right 82% of the time, at 0.8-1.0 94%, below 0.2 47%; at 0.5 no run was
# acted on wrongly (11.4% without a read-back; 0.8% at 0.45), and 14.0% of the runs were
# right programs asked about. The fragment's mean, the figure before, left 4.5% wrong at
# 0.7 (8.0% asked) and 3.0% at 0.8 (12.1% asked).
READ_BACK_BELOW = 0.5
_COMMAND_KINDS = frozenset({"action", "class", "colour"})


def _letters(text: str) -> str:
    return "".join(c for c in text.lower() if c.isalnum())


def doubtful_words(sequence: CommandSequence, vocabulary: Vocabulary | None = None,
                   below: float = READ_BACK_BELOW) -> tuple[Word, ...]:
    """The action, object and colour words the command used that the recogniser was unsure
    of: confidence below ``below``, or changed by vocabulary repair ("poor" -> pour), or
    taken for an action by understanding from their sound alone."""
    from nmm_hri.vocabulary import default_vocabulary, split_tokens

    vocab = vocabulary or default_vocabulary()
    ignored = set(sequence.ignored_words)
    out: list[Word] = []
    for w in sequence.transcript:
        kinds = {k[0] for t in split_tokens(w.text) if (k := vocab.classify(t))}
        if not kinds & _COMMAND_KINDS or w.text in ignored:
            continue
        if w.confidence < below or was_repaired(w):
            out.append(w)
    # and the action words understanding took by their sound alone ("tout" as "tidy")
    out.extend(w for w in sequence.guessed if w.text not in {o.text for o in out})
    return tuple(out)


def was_repaired(w: Word) -> bool:
    """Whether vocabulary repair changed the word by sound ("Bick." -> pick); punctuation,
    capitals and number words written as digits are not a repair."""
    return w.raw is not None and _letters(w.raw) != _letters(w.text) \
        and not any(ch.isdigit() for ch in w.text)


def read_back_question(words: Iterable[Word]) -> str | None:
    said = list(dict.fromkeys(w.text for w in words))
    if not said:
        return None
    return "Did you say " + ", ".join(f"'{t}'" for t in said) + "?"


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
        verdict = Verdict.CLARIFY if plan.verdict_hint is Verdict.CLARIFY else Verdict.REJECTED
        return Outcome(sequence, plan.intention, None, None, None, verdict, plan.reason,
                       plan.backend or planner.name, plan.notes)
    verifier = verifier or Verifier()
    program = adjust(plan.program, scene) if adjust is not None else plan.program
    report, verified = verifier.verify(program, scene)
    read_back = read_back_question(doubtful_words(sequence)) \
        if report.verdict is Verdict.OK else None
    return Outcome(sequence, plan.intention, program, report, verified, report.verdict,
                   report.reason, plan.backend or planner.name, plan.notes, read_back)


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
    taps = tuple(taps)
    sequence = fuse(words, rays, scene.objects, vocabulary, fusion_config, skeletons, taps,
                    holding=scene.holding)
    outcome = plan_and_verify(sequence, scene, planner=planner, verifier=verifier)
    ignored = unused_taps(sequence, taps)
    return dataclasses.replace(outcome, ignored_taps=ignored) if ignored else outcome


def interpret_as_live(
    words: Iterable[Word],
    rays: Iterable[PointingRay],
    scene: SceneState,
    *,
    planner: Planner | None = None,
    fusion_config: FusionConfig | None = None,
) -> Outcome:
    """What the robot ends up doing with a recorded utterance, as the runtime hears it: a
    "stop" closes the command at once (nothing moves), and the words said after it begin
    the next command ("Stop. Put it down.": InteractionSystem opens a new command after a
    close). The outcome of the last command is returned."""
    words, rays = sorted(words, key=lambda w: w.t_start), list(rays)
    while True:
        fuser = CommandFuser(scene.objects, config=fusion_config, holding=scene.holding)
        for ray in rays:
            fuser.add_ray(ray)
        rest: list[Word] = []
        for k, word in enumerate(words):
            fuser.poll(word.t_start)
            fuser.add_word(word)
            if fuser.closed:
                rest = words[k + 1:]
                break
        sequence = fuser.finish()
        if sequence.closed_by != "stop" or not rest:
            return plan_and_verify(sequence, scene, planner=planner)
        words = rest


def unused_taps(sequence: CommandSequence, taps: Iterable[tuple[float, str]]
                ) -> tuple[tuple[float, str], ...]:
    """The taps no pronoun of the fused command took. Fusion matches taps to the
    command's pronouns in time order (the first tap is "this", the next "that"), so the
    taps after the last pronoun's are unused: a second tap for one "this", a tap with
    "the red cup" (no pronoun), a tap on a command that was cancelled."""
    pronouns = {(s.pronoun, s.pronoun_t) for s in sequence.subcommands if s.pronoun}
    return tuple(sorted(taps)[len(pronouns):])
