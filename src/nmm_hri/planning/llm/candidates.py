"""Candidate intentions for a command, built from the action definitions and the scene.

The tiny offline models are weak free-form generators, so the model's job is narrowed to
choosing among candidates that are already well-formed: each candidate uses only actions
from actions.toml, only objects in the scene, and every object chosen by pointing exactly
where it was pointed at. Candidates come from
- what fusion understood (the rules' reading),
- a tolerant re-reading of the words: paraphrases and mishearings from lexicon.toml,
  near-miss spellings of action and class words, pronouns matched to the pointing,
- the example tasks of examples.toml whose words are close (multi-step household tasks).
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

from nmm_hri.messages import CommandSequence, IntentStep, ParamValue, SceneState, Word
from nmm_hri.planning.llm.prompt import Example, PromptData
from nmm_hri.vocabulary import (
    Vocabulary,
    is_number_word,
    parse_number,
    split_tokens,
)

_UNITS = {"degrees": "angle_deg", "centimetres": "distance_m", "seconds": "hold_s",
          "passes": "passes"}
_FILLER = frozenset("a an the it to of for me my please could would can you will and then "
                    "now with one up down away into onto in on at over from just".split())


@dataclass(frozen=True)
class Pointed:
    """An object chosen by pointing while a pronoun was spoken (fusion's choice: fixed)."""

    word: str
    t: float
    object_id: str


@dataclass(frozen=True)
class CandidateIntention:
    steps: tuple[IntentStep, ...]
    origin: str  # "fusion", "reading", "task:<say>"
    prior: float  # heuristic plausibility in [0, 1]

    @property
    def key(self) -> tuple[tuple[str, str | None], ...]:
        return tuple((s.action, s.object_id) for s in self.steps)


def pointed_from_sequence(sequence: CommandSequence) -> tuple[Pointed, ...]:
    found = [Pointed(s.pronoun, s.pronoun_t, s.object_id) for s in sequence.subcommands
             if s.pronoun and s.object_id and s.pronoun_t is not None]
    return tuple(sorted(found, key=lambda p: p.t))


@dataclass(frozen=True)
class _Token:
    text: str
    t: float


def _tokens(words: Sequence[Word]) -> list[_Token]:
    return [_Token(tok, w.t_start) for w in words for tok in split_tokens(w.text)]


class Reader:
    """A tolerant reading of the words: actions, objects and metrics, with alternatives."""

    def __init__(self, vocab: Vocabulary, data: PromptData, fuzzy_cutoff: float = 0.75) -> None:
        self.vocab = vocab
        self.data = data
        self.cutoff = fuzzy_cutoff
        self.action_words: dict[str, str] = {}
        for name, a in vocab.actions.items():
            for w in a.words:
                self.action_words[w] = name
        self.lexicon: dict[str, str] = {}
        for name, words in data.lexicon.items():
            for w in words:
                if vocab.classify(w) is None:  # a command word keeps its meaning
                    self.lexicon[w] = name
        self.class_words = {w: c for c, info in vocab.classes.items() for w in info.words}

    def action_of(self, token: str) -> tuple[str, float] | None:
        """(action, confidence) for a token that names an action, exactly or nearly."""
        if token in self.action_words:
            return self.action_words[token], 1.0
        if token in self.lexicon:
            return self.lexicon[token], 0.8
        if len(token) < 3 or token in _FILLER or self.vocab.classify(token) is not None:
            return None
        pool = list(self.action_words) + list(self.lexicon)
        close = difflib.get_close_matches(token, pool, n=1, cutoff=self.cutoff)
        if close and close[0][0] == token[0]:
            w = close[0]
            return self.action_words.get(w) or self.lexicon[w], 0.5
        return None

    def class_of(self, token: str) -> str | None:
        if token in self.class_words:
            return self.class_words[token]
        if len(token) < 3 or token in _FILLER or self.vocab.classify(token) is not None:
            return None
        close = difflib.get_close_matches(token, list(self.class_words), n=1, cutoff=0.8)
        return self.class_words[close[0]] if close else None


@dataclass
class _Slot:
    object_id: str | None = None
    cls: str | None = None
    colour: str | None = None
    pointed: bool = False


@dataclass
class _Draft:
    action: str
    confidence: float
    slots: list[_Slot]
    metrics: dict[str, ParamValue]


def _resolve_named(slot: _Slot, scene: SceneState, exclude: set[str]) -> str | None:
    cands = [o for o in scene.objects if o.id not in exclude]
    if slot.cls is not None:
        cands = [o for o in cands if o.cls == slot.cls]
    if slot.colour is not None:
        cands = [o for o in cands if o.colour == slot.colour]
    if slot.cls is None and slot.colour is None:
        return None
    return cands[0].id if len(cands) == 1 else None


def read_drafts(tokens: Sequence[_Token], pointed: Sequence[Pointed], scene: SceneState,
                reader: Reader) -> list[_Draft]:
    """Walk the tokens: an action opens a draft; pronouns, class and colour words fill slots."""
    vocab = reader.vocab
    by_time = {round(p.t, 4): p for p in pointed}
    pronouns = set(vocab.control.get("pronouns", ()))
    drafts: list[_Draft] = []
    pending: list[_Slot] = []  # slots spoken before any action
    number: list[str] = []

    def slots() -> list[_Slot]:
        return drafts[-1].slots if drafts else pending

    def flush_number(next_token: str | None) -> None:
        if not number or not drafts:
            number.clear()
            return
        value = parse_number(list(number))
        number.clear()
        if value is None:
            return
        kind = vocab.classify(next_token) if next_token else None
        draft = drafts[-1]
        if kind is not None and kind[0] == "control" and kind[1] in _UNITS:
            metric = _UNITS[kind[1]]
        elif value >= 10 and "angle_deg" in vocab.actions[draft.action].defaults:
            metric = "angle_deg"  # "pour it ninety": a bare, large number is the angle
        else:
            return  # "the blue one" is not one degree
        draft.metrics[metric] = (value / 100.0 if metric == "distance_m"
                                 else int(value) if metric == "passes" else value)

    used_pointed: set[float] = set()
    for tok in tokens:
        text = tok.text
        if is_number_word(text) and text not in ("a", "and"):
            number.append(text)
            continue
        flush_number(text)
        kind = vocab.classify(text)
        if text in pronouns:
            p = by_time.get(round(tok.t, 4))
            if p is not None and p.t not in used_pointed:
                used_pointed.add(p.t)
                slot = _Slot(object_id=p.object_id, pointed=True)
                cur = slots()
                if cur and not cur[-1].pointed and cur[-1].object_id is None:
                    cur[-1].object_id, cur[-1].pointed = p.object_id, True
                else:
                    cur.append(slot)
            continue
        if kind is not None and kind[0] == "control" and drafts:
            group = kind[1]
            if group in ("slow", "fast"):
                drafts[-1].metrics["speed"] = group
            elif group in ("left", "right", "away", "toward_user"):
                drafts[-1].metrics["direction"] = group
            continue
        if kind is not None and kind[0] == "colour":
            cur = slots()
            if cur and cur[-1].colour is None and cur[-1].cls is None and not cur[-1].pointed:
                cur[-1].colour = kind[1]
            else:
                cur.append(_Slot(colour=kind[1]))
            continue
        action = reader.action_of(text) if (kind is None or kind[0] == "action") else None
        if action is not None:
            drafts.append(_Draft(action[0], action[1], list(pending), {}))
            pending = []
            continue
        cls = kind[1] if kind is not None and kind[0] == "class" else reader.class_of(text)
        if cls is not None:
            cur = slots()
            if cur and cur[-1].cls is None and (cur[-1].colour is not None or cur[-1].pointed):
                cur[-1].cls = cls
            else:
                cur.append(_Slot(cls=cls))
    flush_number(None)
    if pending and drafts:
        drafts[-1].slots.extend(pending)
    for d in drafts:
        taken = {s.object_id for s in d.slots if s.object_id}
        for s in d.slots:
            if s.object_id is None:
                s.object_id = _resolve_named(s, scene, set())
                if s.object_id and s.object_id in taken and s.cls is None:
                    s.object_id = None
    return drafts


def steps_from_drafts(drafts: Sequence[_Draft], scene: SceneState, vocab: Vocabulary
                      ) -> tuple[IntentStep, ...] | None:
    """Drafts -> intention steps, by the action's object role (as fusion does)."""
    out: list[IntentStep] = []
    for d in drafts:
        role = vocab.actions[d.action].object_role
        objs = [s.object_id for s in d.slots if s.object_id]
        params = tuple(sorted(d.metrics.items()))
        if role == "target" and len(objs) >= 2:
            out.append(IntentStep("pick", objs[0]))
            out.append(IntentStep(d.action, objs[1], params))
        elif role == "contact" and len(objs) >= 2:
            near = (("near", objs[1]),)
            out.append(IntentStep(d.action, objs[0], tuple(sorted(params + near))))
        elif role in ("grasp", "target", "contact"):
            if not objs:
                return None
            out.append(IntentStep(d.action, objs[0], params))
        elif role == "area":
            first = scene.get(objs[0]) if objs else None
            area = first.id if first is not None and first.cls != "towel" else None
            out.append(IntentStep(d.action, area, params))
        else:
            out.append(IntentStep(d.action, None, params))
    return tuple(out)


def instantiate_example(example: Example, pointed: Sequence[Pointed], scene: SceneState,
                        vocab: Vocabulary) -> tuple[IntentStep, ...] | None:
    """An example's steps in this scene: "@k" -> k-th pointed object, "blue cup" -> its id."""
    out: list[IntentStep] = []
    for step in example.steps:
        ref = step.object
        oid: str | None = None
        if ref is not None and ref.startswith("@"):
            k = int(ref[1:]) - 1
            if not 0 <= k < len(pointed):
                return None
            oid = pointed[k].object_id
        elif ref is not None:
            words = ref.split()
            cls = words[-1]
            colour = words[0] if len(words) > 1 else None
            matches = [o for o in scene.objects if o.cls == cls
                       and (colour is None or o.colour == colour)]
            if not matches:
                return None
            oid = matches[0].id
        out.append(IntentStep(step.action, oid))
    return tuple(out)


def _content(tokens: Sequence[str], vocab: Vocabulary) -> set[str]:
    pronouns = set(vocab.control.get("pronouns", ()))
    return {t for t in tokens if t not in _FILLER and t not in pronouns}


def build_candidates(sequence: CommandSequence, scene: SceneState, vocab: Vocabulary,
                     data: PromptData, pointed: Sequence[Pointed] = (),
                     reader: Reader | None = None) -> list[CandidateIntention]:
    """All distinct candidate intentions, most plausible (by heuristic prior) first."""
    reader = reader or Reader(vocab, data)
    pointed = tuple(pointed) or pointed_from_sequence(sequence)
    tokens = _tokens(sequence.transcript)
    out: dict[tuple[tuple[str, str | None], ...], CandidateIntention] = {}

    def add(steps: tuple[IntentStep, ...] | None, origin: str, prior: float) -> None:
        if not steps:
            return
        c = CandidateIntention(steps, origin, prior)
        old = out.get(c.key)
        if old is None or old.prior < prior:
            out[c.key] = c

    ignored = [t for t in sequence.ignored_words if t not in _FILLER]
    if sequence.subcommands:
        fused = tuple(IntentStep(s.action, s.object_id, s.metrics) for s in sequence.subcommands)
        clean = sequence.status.value == "complete" and not ignored
        add(fused, "fusion", 0.9 if clean else 0.5)
    drafts = read_drafts(tokens, pointed, scene, reader)
    if drafts:
        conf = min(d.confidence for d in drafts)
        reading = steps_from_drafts(drafts, scene, vocab)
        add(reading, "reading", 0.45 + 0.4 * conf)
        fused_c = next((c for c in out.values() if c.origin == "fusion"), None)
        if reading and fused_c is not None and fused_c.key == tuple(
                (s.action, s.object_id) for s in reading):
            # same reading: fusion's metrics, less the numbers the careful reading rejected
            # ("the blue one" is not one degree)
            merged = tuple(
                IntentStep(f.action, f.object_id, tuple(
                    (k, v) for k, v in f.params
                    if not isinstance(v, int | float) or isinstance(v, bool) or r.param(k) == v
                    or k == "near"))
                for f, r in zip(fused_c.steps, reading, strict=True))
            out[fused_c.key] = CandidateIntention(merged, "fusion", fused_c.prior)
        # each single action on its own (an extra misheard "action" word is common)
        if len(drafts) > 1:
            for d in drafts:
                add(steps_from_drafts([d], scene, vocab), "reading-part", 0.3 * d.confidence)
    said = _content([t.text for t in tokens], vocab)
    for ex in data.examples:
        if not ex.steps:
            continue
        sim = len(said & _content(list(ex.tokens), vocab)) / max(1, len(said | _content(
            list(ex.tokens), vocab)))
        if sim >= 0.25:
            add(instantiate_example(ex, pointed, scene, vocab), f"example:{ex.say}",
                (0.5 if ex.task else 0.3) * sim + 0.2)
    return sorted(out.values(), key=lambda c: -c.prior)
