"""The language-model planner: candidates from the action definitions, the model chooses.

Flow for one complete or clarify-worthy command sequence:
1. build candidate intentions (fusion's reading, a tolerant re-reading of the words,
   retrieved example tasks); keep those the rule compiler turns into a program;
2. one candidate, or one whose prior leads the rest by more than ``model_margin``: use it
   (the model is not called; the notes and the log say so); several close: the model chooses
   (``local``: log-likelihood of each candidate; ``openai``: a JSON answer constrained to
   the candidates' indices). Modes "intention" and "program" instead let the model write
   the intention / the skill program itself under a JSON schema built from the API and
   the scene (for capable endpoints);
3. a reply that does not parse is retried once, then reported, never executed;
4. cross-check against the fused command (pointed objects used, spoken actions present);
   a disagreement falls back to the rules or asks the user, with a note saying which.
Replies are cached on disk keyed by the full request.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

from nmm_hri.messages import (
    ActionProgram,
    CommandSequence,
    FusionStatus,
    Intention,
    IntentStep,
    SceneState,
    Verdict,
)
from nmm_hri.planning.base import PlanResult
from nmm_hri.planning.guard import GUARD_REASON, guard_words_heard
from nmm_hri.planning.intention import describe_step
from nmm_hri.planning.llm.backends import Backend, BackendError, ScoringBackend
from nmm_hri.planning.llm.cache import ReplyCache
from nmm_hri.planning.llm.candidates import (
    CandidateIntention,
    Pointed,
    Reader,
    build_candidates,
    pointed_from_sequence,
)
from nmm_hri.planning.llm.crosscheck import cross_check
from nmm_hri.planning.llm.parse import (
    ReplyError,
    parse_choice_reply,
    parse_intention_reply,
    parse_program_reply,
)
from nmm_hri.planning.llm.prompt import (
    PlanRequest,
    PromptData,
    assemble_messages,
    load_prompt_data,
    render_steps,
)
from nmm_hri.planning.llm.schema import choice_schema, intention_schema, program_schema
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.planning.rules import CompileError, compile_intention
from nmm_hri.verify import Verifier
from nmm_hri.vocabulary import Vocabulary, default_vocabulary

log = logging.getLogger(__name__)

MODES = ("choose", "intention", "program")


@dataclass(frozen=True)
class LLMPlannerConfig:
    """mode: "choose" (score/choose candidates; the default, right for tiny models),
    "intention" (the model writes the action steps) or "program" (the skill calls).
    prior_weight: how much the candidates' heuristic prior adds to the model's score.
    calibrate: weight of the calibration by the score of each option when nothing was said.
    prior_weight 2.0 and calibrate 0.5 were chosen on the bench's tune split (the smallest
    prior weight that reached the best tune accuracy); see the report in bench/planner.py.
    fallback: "rules" (use the rule compiler on disagreement or failure) or "clarify"."""

    mode: str = "choose"
    k_examples: int = 0  # 0: every example, in a system message that never changes
    max_options: int = 6
    max_tokens: int = 200
    prior_weight: float = 2.0
    fallback: str = "rules"
    calibrate: float = 0.5  # subtract this times each option's score with nothing said
    # A candidate whose weighted prior trails the best by more than this is not scored, and
    # with one left the model is not called. Tune split (160 commands, with and without
    # lexicon.toml): the model's calibrated preference between the two best candidates had
    # median 0.37-0.40, p75 0.46-0.61; asking it always (margin 100) changed no answer
    # there, and each call costs 0.3-3 s on a shared core.
    model_margin: float = 0.5
    # "literal": a command the understanding stage read completely (every word explained,
    # fusion COMPLETE) is compiled as read; the model only chooses where the words leave
    # a choice. On the hand-written language corpus (tune, 420 items) letting the model
    # re-read complete commands turned 0.95% wrong (rules) into 11.9% wrong. "choose": the
    # old behaviour, candidates re-read from the transcript even for complete commands.
    complete: str = "literal"


def render_option(steps: Sequence[IntentStep], pointed: Sequence[Pointed] = (),
                  scene: SceneState | None = None) -> str:
    """A candidate as the model reads (and scores) it, in the examples' words:
    'pick @1, then pour @2' (@k: the k-th object pointed at), 'pick bottle' (by class)."""
    refs: dict[str, str] = {}
    for k, p in enumerate(pointed, start=1):
        refs.setdefault(p.object_id, f"@{k}")

    def name(oid: str) -> str:
        if oid in refs:
            return refs[oid]
        obj = scene.get(oid) if scene is not None else None
        return obj.cls if obj is not None else oid

    return ", then ".join(s.action + (f" {name(s.object_id)}" if s.object_id else "")
                          for s in steps)


class LLMPlanner:
    """A Planner (planning.base) backed by a language model; see the module docstring.

    repairs_speech: unlike the rules, it is worth calling on a sequence fusion could not
    complete (status clarify: "poor it there" has no action word fusion knows).
    """

    repairs_speech = True

    def __init__(
        self,
        backend: Backend,
        config: LLMPlannerConfig | None = None,
        *,
        cache: ReplyCache | None = None,
        vocabulary: Vocabulary | None = None,
        prompt_data: PromptData | None = None,
    ) -> None:
        self.backend = backend
        self.config = config or LLMPlannerConfig()
        if self.config.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}; got {self.config.mode!r}")
        self.name = backend.name
        self.cache = cache
        self.vocab = vocabulary or default_vocabulary()
        self.data = prompt_data or load_prompt_data(vocabulary=self.vocab)
        self.reader = Reader(self.vocab, self.data)
        self.rules = RulePlanner(self.vocab)
        self.verifier = Verifier(self.vocab)
        self.model_calls = 0
        self._blank: dict[str, float] = {}
        warm = getattr(backend, "warm", None)
        if callable(warm) and self.config.mode == "choose" and self.config.k_examples <= 0:
            system = assemble_messages(PlanRequest("", (), "", SceneState(())), self.data,
                                       self.vocab, answer="text")[0]
            warm([system])

    # ------------------------------------------------------------------ model calls
    def _cache_request(self, kind: str, messages: list[dict[str, str]], extra: Any
                       ) -> dict[str, Any]:
        return {"backend": self.backend.name, "model": self.backend.model, "kind": kind,
                "messages": messages, "extra": extra}

    def _complete(self, messages: list[dict[str, str]], schema: dict[str, Any], attempt: int
                  ) -> str:
        request = self._cache_request("complete", messages, {"schema": schema, "try": attempt})
        if self.cache is not None:
            hit = self.cache.get(request)
            if isinstance(hit, str):
                return hit
        self.model_calls += 1
        reply = self.backend.complete(messages, schema, self.config.max_tokens)
        if self.cache is not None:
            self.cache.put(request, reply)
        return reply

    def _score(self, messages: list[dict[str, str]], options: list[str]) -> list[float]:
        request = self._cache_request("score", messages, {"options": options})
        if self.cache is not None:
            hit = self.cache.get(request)
            if isinstance(hit, list) and len(hit) == len(options):
                return [float(x) for x in hit]
        self.model_calls += 1
        scores = cast(ScoringBackend, self.backend).score(messages, options)
        if self.cache is not None:
            self.cache.put(request, scores)
        return scores

    def _blank_scores(self, options: list[str]) -> list[float]:
        """Each option's score when nothing was said or shown: one fixed prompt, so every
        option is scored once per process (options name pointed objects as @1, @2)."""
        missing = [o for o in dict.fromkeys(options) if o not in self._blank]
        if missing:
            blank = assemble_messages(PlanRequest("", (), "", SceneState(())), self.data,
                                      self.vocab, answer="text",
                                      k_examples=self.config.k_examples)
            self._blank.update(zip(missing, self._score(blank, missing), strict=True))
        return [self._blank[o] for o in options]

    def _ask(self, messages: list[dict[str, str]], schema: dict[str, Any], parse: Any) -> Any:
        """Complete and parse; a reply that does not parse is retried once, then raised."""
        try:
            return parse(self._complete(messages, schema, 0))
        except ReplyError as first:
            log.info("model reply rejected (%s); retrying once", first)
            try:
                return parse(self._complete(messages, schema, 1))
            except ReplyError as second:
                raise ReplyError(f"the model's answer was not valid twice: {second}") from None

    # ------------------------------------------------------------------ planning
    def _request(self, sequence: CommandSequence, scene: SceneState, pointed: Sequence[Pointed],
                 options: Sequence[str] = ()) -> PlanRequest:
        fused = "; ".join(describe_step(IntentStep(s.action, s.object_id, s.metrics))
                          for s in sequence.subcommands)
        return PlanRequest(
            utterance=" ".join(w.text for w in sequence.transcript),
            pointed=tuple((p.word, p.object_id) for p in pointed),
            fused=fused, scene=scene, options=tuple(options),
        )

    def _with_params(self, actions: Sequence[tuple[str, str | None]],
                     sequence: CommandSequence) -> tuple[IntentStep, ...]:
        """Metrics the person spoke stay with the action they were spoken for."""
        pool = [(s.action, s.metrics) for s in sequence.subcommands if s.metrics]
        out = []
        for action, obj in actions:
            params: tuple[Any, ...] = ()
            for i, (a, m) in enumerate(pool):
                if a == action:
                    params = m
                    pool.pop(i)
                    break
            out.append(IntentStep(action, obj, params))
        return tuple(out)

    def _compile(self, steps: tuple[IntentStep, ...], scene: SceneState
                 ) -> tuple[Intention, ActionProgram] | None:
        intention = Intention(steps, ", then ".join(describe_step(s) for s in steps))
        try:
            program = compile_intention(intention, scene, self.vocab)
        except CompileError:
            return None
        return intention, ActionProgram(program.steps, source=f"llm:{self.name}")

    def _fallback(self, sequence: CommandSequence, scene: SceneState, why: str,
                  notes: list[str]) -> PlanResult:
        if self.config.fallback == "rules" and sequence.status is FusionStatus.COMPLETE:
            result = self.rules.plan(sequence, scene)
            notes.append(f"{why}; fell back to rules")
            if result.program is not None:
                report, verified = self.verifier.verify(result.program, scene)
                if verified is None:  # never hand on a program that is already known bad
                    return PlanResult(result.intention, None, report.reason,
                                      report.verdict, f"{self.name}->rules", tuple(notes))
            return PlanResult(result.intention, result.program, result.reason or why,
                              result.verdict_hint, f"{self.name}->rules", tuple(notes))
        notes.append(f"{why}; asking the user")
        reason = sequence.reason if sequence.reason and not sequence.subcommands else why
        return PlanResult(None, None, reason, Verdict.CLARIFY, self.name, tuple(notes))

    def plan(self, sequence: CommandSequence, scene: SceneState,
             pointed: Sequence[Pointed] | None = None) -> PlanResult:
        """Plan a command. pointed: every object chosen by pointing (default: those fusion
        attached to a sub-command); pass all of them to let orphan pronouns count."""
        notes: list[str] = []
        if sequence.status in (FusionStatus.CANCELLED, FusionStatus.REJECTED):
            return PlanResult(None, None, sequence.reason or "nothing to do", Verdict.REJECTED,
                              self.name)
        pointed = tuple(pointed) if pointed is not None else pointed_from_sequence(sequence)
        flagged = guard_words_heard(sequence, self.data.guard_words)
        if flagged:
            notes.append(f"guard words {', '.join(flagged)}: not planned")
            return PlanResult(None, None, GUARD_REASON, Verdict.CLARIFY, self.name, tuple(notes))
        if sequence.status is FusionStatus.COMPLETE and self.config.complete == "literal":
            notes.append("the understanding stage read every word: compiled as read")
            literal = self.rules.plan(sequence, scene)
            if literal.program is not None:
                report, verified = self.verifier.verify(literal.program, scene)
                if verified is None:  # never hand on a program that is already known bad
                    return PlanResult(literal.intention, None, report.reason,
                                      report.verdict, self.name, tuple(notes))
            return PlanResult(literal.intention, literal.program, literal.reason,
                              literal.verdict_hint, self.name, (*notes, *literal.notes))
        try:
            relaxed = False
            if self.config.mode == "choose":
                picked = self._choose(sequence, scene, pointed, notes)
                chosen = None if picked is None else picked[0]
                relaxed = picked is not None and picked[1]
            else:
                chosen = self._generate(sequence, scene, pointed, notes)
        except (BackendError, ReplyError) as exc:
            return self._fallback(sequence, scene, str(exc), notes)
        if chosen is None:
            return self._fallback(sequence, scene, "I could not work out what to do", notes)
        intention, program = chosen
        if relaxed:
            notes.append("a spoken action word was taken as another action: its literal action "
                         "cannot use what you pointed at")
        problems = cross_check(intention, program, sequence, pointed, spoken=not relaxed)
        if problems:
            return self._fallback(sequence, scene, "; ".join(problems), notes)
        return PlanResult(intention, program, "", Verdict.OK, self.name, tuple(notes))

    def _choose(self, sequence: CommandSequence, scene: SceneState, pointed: Sequence[Pointed],
                notes: list[str]) -> tuple[tuple[Intention, ActionProgram], bool] | None:
        """The chosen candidate's (intention, program), and whether it reinterprets a spoken
        action word."""
        compiled: dict[tuple[tuple[IntentStep, ...], bool],
                       tuple[Intention, ActionProgram] | None] = {}

        refused = [False]  # a literal reading the verifier refused: do not reinterpret it

        def accept(steps: tuple[IntentStep, ...], relaxed: bool) -> bool:
            if (steps, relaxed) not in compiled:
                result = self._compile(steps, scene)
                if result is not None and cross_check(result[0], result[1], sequence, pointed,
                                                      spoken=not relaxed):
                    result = None
                if result is not None and self.verifier.verify(result[1], scene)[1] is None:
                    refused[0] |= not relaxed
                    result = None
                compiled[(steps, relaxed)] = result
            return compiled[(steps, relaxed)] is not None

        candidates = build_candidates(
            sequence, scene, self.vocab, self.data, pointed, self.reader,
            accept=accept,
            may_reinterpret=lambda: not refused[0],
        )[: self.config.max_options]
        chosen: list[tuple[CandidateIntention, Intention, ActionProgram]] = []
        for cand in candidates:
            result = compiled.get((cand.steps, cand.reinterpreted))
            if result is not None:
                chosen.append((cand, *result))
        if not chosen:
            return None
        if len(chosen) > 1 and self.config.model_margin > 0:
            top = self.config.prior_weight * max(c[0].prior for c in chosen)
            close = [c for c in chosen
                     if top - self.config.prior_weight * c[0].prior <= self.config.model_margin]
            if len(close) == 1:
                notes.append(f"answered by the candidates' prior ({close[0][0].origin}): the "
                             f"{len(chosen) - 1} others trail by more than the model can move")
                log.info("planner path: prior (%s), model not called", close[0][0].origin)
                return (close[0][1], close[0][2]), close[0][0].reinterpreted
            chosen = close
        ranked = sorted((c[0].prior for c in chosen), reverse=True)
        gap = self.config.prior_weight * (ranked[0] - ranked[1]) if len(ranked) > 1 else 0.0
        if len(chosen) == 1:
            notes.append(f"one candidate ({chosen[0][0].origin}); the model was not needed")
            log.info("planner path: %s, model not needed", chosen[0][0].origin)
            return (chosen[0][1], chosen[0][2]), chosen[0][0].reinterpreted
        options = [render_option(c[1].steps, pointed, scene) for c in chosen]
        if len(set(options)) < len(options):  # two objects of one class: name them by id
            options = [render_option(c[1].steps) for c in chosen]
        request = self._request(sequence, scene, pointed)
        if hasattr(self.backend, "score"):
            messages = assemble_messages(request, self.data, self.vocab, answer="text",
                                         k_examples=self.config.k_examples)
            scores = self._score(messages, options)
            if self.config.calibrate:
                # domain-conditional PMI: a tiny model's taste for some answers, whatever
                # was said, is scored with an empty utterance and taken out
                base = self._blank_scores(options)
                scores = [s - self.config.calibrate * b for s, b in zip(scores, base, strict=True)]
            total = [s + self.config.prior_weight * c[0].prior
                     for s, c in zip(scores, chosen, strict=True)]
            best = max(range(len(total)), key=lambda i: total[i])
        else:
            request = self._request(sequence, scene, pointed, options)
            messages = assemble_messages(request, self.data, self.vocab,
                                         k_examples=self.config.k_examples)
            best = self._ask(messages, choice_schema(len(options)),
                             lambda text: parse_choice_reply(text, len(options)))
        notes.append(f"the model chose {options[best]!r} ({chosen[best][0].origin}) "
                     f"among {len(options)} candidates (prior gap {gap:.2f})")
        log.info("planner path: model chose %r among %d", options[best], len(options))
        return (chosen[best][1], chosen[best][2]), chosen[best][0].reinterpreted

    def _generate(self, sequence: CommandSequence, scene: SceneState,
                  pointed: Sequence[Pointed], notes: list[str]
                  ) -> tuple[Intention, ActionProgram] | None:
        messages = assemble_messages(self._request(sequence, scene, pointed), self.data,
                                     self.vocab, k_examples=self.config.k_examples)
        if self.config.mode == "intention":
            actions = self._ask(messages, intention_schema(scene, self.vocab),
                                lambda text: parse_intention_reply(text, scene, self.vocab))
            if not actions:
                return None
            result = self._compile(self._with_params(actions, sequence), scene)
            if result is None:
                said = render_steps([{"action": a, "object": o} for a, o in actions])
                notes.append(f"the model's intention {said} does not compile")
            return result
        messages[-1] = {"role": "user", "content": messages[-1]["content"] + (
            '\nAnswer with the skill program: {"program":[{"skill":...,<arguments>}]}.')}
        program = self._ask(messages, program_schema(scene),
                            lambda text: parse_program_reply(text, scene,
                                                             source=f"llm:{self.name}"))
        if not program.steps:
            return None
        summary = ", then ".join(c.skill for c in program.steps)
        steps = tuple(IntentStep(_action_of_skill(c.skill, self.vocab),
                                 _first_object(c.as_dict(), scene)) for c in program.steps)
        return Intention(steps, summary), program


def _action_of_skill(skill: str, vocab: Vocabulary) -> str:
    for name, action in vocab.actions.items():
        if any(t.get("skill") == skill for t in action.steps) and len(action.steps) == 1:
            return name
    return skill


def _first_object(call: dict[str, Any], scene: SceneState) -> str | None:
    for key, value in call.items():
        if key != "skill" and isinstance(value, str) and scene.get(value) is not None:
            return value
    return None

