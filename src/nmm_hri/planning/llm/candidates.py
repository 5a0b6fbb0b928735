"""Candidate intentions for a command, built from the action definitions and the scene.

The tiny offline models are weak free-form generators, so the model's job is narrowed to
choosing among candidates that are already well-formed: each candidate uses only actions
from actions.toml, only objects in the scene, and every object chosen by pointing exactly
where it was pointed at. Candidates come from
- what fusion understood (the rules' reading),
- a tolerant re-reading of the words: paraphrases and mishearings from lexicon.toml,
  near-miss spellings of action and class words, pronouns matched to the pointing,
- the example tasks of examples.toml whose words are close (multi-step household tasks).

Each candidate's prior adds how well its reading fits the closest example's sentence frame
(:func:`frame_fit`): a word no data file knows takes the action an example has at the same
place in the same shape ("deliver me that bottle" ~ "bring me that bottle"). Each word read
as an action it does not say costs (Occam), and so does each word a literal reading leaves
unexplained; a spoken number no step can use counts against a reading.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from nmm_hri.messages import CommandSequence, IntentStep, ParamValue, PointedAt, SceneState, Word
from nmm_hri.planning.llm.prompt import Example, PromptData
from nmm_hri.vocabulary import (
    UNIT_METRIC,
    Vocabulary,
    is_number_word,
    metric_value,
    parse_number,
    split_tokens,
)

# common English function words: never an action, never an object (not tuned per command)
_FILLER = frozenset("""a an the it its to of for me my mine please could would can you your
will shall should and or then now with one up down out off in into on onto at over from by
just also so that's it's i i'd i'm we us our want like need let lets let's do does did be
is are was were been am this these those some any all too very uh um er ah oh hey okay ok
right there here as if but not no yes again more bit little maybe""".split())
MAX_COMBINATIONS = 400
FIT_WEIGHT = 5.0  # how much the closest example's sentence frame adds to a candidate's prior

# An object chosen by pointing while a pronoun was spoken (fusion's choice: fixed).
Pointed = PointedAt


@dataclass(frozen=True)
class CandidateIntention:
    steps: tuple[IntentStep, ...]
    origin: str  # "fusion", "reading", "example:<say>", "guess", "reinterpret"
    prior: float  # heuristic plausibility in [0, 1]
    reinterpreted: bool = False  # a spoken action word was taken as another action

    @property
    def key(self) -> tuple[tuple[str, str | None], ...]:
        return tuple((s.action, s.object_id) for s in self.steps)


def pointed_from_sequence(sequence: CommandSequence) -> tuple[Pointed, ...]:
    """Every pronoun's pointed object as fusion resolved it (sub-commands' choices win)."""
    found = {(s.pronoun, s.pronoun_t): Pointed(s.pronoun, s.pronoun_t, s.object_id)
             for s in sequence.subcommands
             if s.pronoun and s.object_id and s.pronoun_t is not None}
    for p in sequence.pointed:
        found.setdefault((p.word, p.t), Pointed(p.word, p.t, p.object_id))
    return tuple(sorted(found.values(), key=lambda p: p.t))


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
        self._frames: list[tuple[str, ...]] | None = None

    def example_frames(self) -> list[tuple[str, ...]]:
        """The sentence frame of every example with steps (see :func:`frame`), built once."""
        if self._frames is None:
            frames = []
            for ex in self.data.examples:
                if ex.steps:
                    toks = [_Token(t, 0.0) for t in split_tokens(ex.say)]
                    frames.append(frame(toks, token_cues(toks, self), self))
            self._frames = frames
        return self._frames

    def action_of(self, token: str) -> tuple[str, float] | None:
        """(action, confidence) for a token that names an action, exactly or nearly."""
        if token in self.action_words:
            return self.action_words[token], 1.0
        if token in self.lexicon:
            return self.lexicon[token], 0.8
        if len(token) < 3 or token in _FILLER or self.vocab.classify(token) is not None:
            return None
        key = _sound(token)
        pool = {_sound(w): w for w in (*self.action_words, *self.lexicon)}
        close = difflib.get_close_matches(key, list(pool), n=1, cutoff=self.cutoff)
        if close and close[0][0] == key[0]:
            w = pool[close[0]]
            return self.action_words.get(w) or self.lexicon[w], 0.5
        return None

    def similarity(self, token: str, kind: str) -> float:
        """How close the token sounds to the nearest action word or class word (0..1)."""
        words = self.class_words if kind == "class" else (*self.action_words, *self.lexicon)
        key = _sound(token)
        return max((difflib.SequenceMatcher(None, key, _sound(w)).ratio() for w in words),
                   default=0.0)

    def class_of(self, token: str) -> str | None:
        if token in self.class_words:
            return self.class_words[token]
        if len(token) < 3 or token in _FILLER or self.vocab.classify(token) is not None:
            return None
        pool = {_sound(w): w for w in self.class_words}
        close = difflib.get_close_matches(_sound(token), list(pool), n=1, cutoff=0.75)
        return self.class_words[pool[close[0]]] if close else None


_SOUNDS = (("ph", "f"), ("ck", "k"), ("c", "k"), ("q", "k"), ("b", "p"), ("d", "t"),
           ("g", "k"), ("z", "s"), ("v", "f"), ("ee", "i"), ("ea", "i"), ("oo", "u"),
           ("ou", "u"), ("ow", "o"), ("y", "i"))


def _sound(word: str) -> str:
    """A crude sound key: voiced/unvoiced pairs merged, doubled letters and spellings folded
    ("bick" ~ "pick", "kleen" ~ "clean", "cupp" ~ "cup")."""
    out = word.lower()
    for a, b in _SOUNDS:
        out = out.replace(a, b)
    folded = [c for i, c in enumerate(out) if i == 0 or c != out[i - 1]]
    return "".join(folded)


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


def token_cues(tokens: Sequence[_Token], reader: Reader) -> list[tuple[str, float] | None]:
    """Per token: (action, confidence) if it names an action (exactly, by lexicon, nearly)."""
    out: list[tuple[str, float] | None] = []
    for tok in tokens:
        kind = reader.vocab.classify(tok.text)
        cue = reader.action_of(tok.text) if kind is None or kind[0] == "action" else None
        if cue is not None and cue[1] < 0.8 and reader.class_of(tok.text) is not None and (
                reader.similarity(tok.text, "class") > reader.similarity(tok.text, "action")):
            cue = None  # "bowel" is a misheard bowl before it is a misheard "power"
        out.append(cue)
    return out


def frame(tokens: Sequence[_Token], cues: Sequence[tuple[str, float] | None], reader: Reader
          ) -> tuple[str, ...]:
    """The sentence's shape with its content abstracted: an action word becomes "A:<action>",
    a pronoun "P", a class word "O", a colour "C", a number "N", a word not understood "?";
    function words stay ("me", "it", "on", "away"): they carry the roles
    ("bring ME that": a recipient; "throw it AWAY"; "put it ON that")."""
    vocab = reader.vocab
    pronouns = set(vocab.control.get("pronouns", ()))
    out = []
    for tok, cue in zip(tokens, cues, strict=True):
        kind = vocab.classify(tok.text)
        if cue is not None:
            out.append(f"A:{cue[0]}")
        elif tok.text in pronouns:
            out.append("P")
        elif is_number_word(tok.text) and tok.text not in ("a", "and", "one"):
            out.append("N")
        elif kind is not None and kind[0] == "colour":
            out.append("C")
        elif (kind is not None and kind[0] == "class") or reader.class_of(tok.text):
            out.append("O")
        elif kind is not None or tok.text in _FILLER:
            out.append(tok.text)
        else:
            out.append("?")
    return tuple(out)


def frame_fit(shape: Sequence[str], reader: Reader) -> float:
    """How well a reading fits the closest example's frame (0..1): reading an unknown word as
    the action that an example has at the same place in the same sentence shape fits best
    ("deliver me that bottle" ~ "bring me that bottle": deliver is pass)."""
    return max((difflib.SequenceMatcher(None, shape, ex, autojunk=False).ratio()
                for ex in reader.example_frames()), default=0.0)


def read_drafts(tokens: Sequence[_Token], cues: Sequence[tuple[str, float] | None],
                pointed: Sequence[Pointed], scene: SceneState, reader: Reader) -> list[_Draft]:
    """Walk the tokens: an action opens a draft; pronouns, class and colour words fill slots.

    cues[i] is token i's action (or None); the caller may substitute alternatives.
    """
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
        if kind is not None and kind[0] == "control" and kind[1] in UNIT_METRIC:
            metric, amount = metric_value(kind[1], value)
        elif value >= 10 and "angle_deg" in vocab.actions[draft.action].defaults:
            metric, amount = "angle_deg", value  # "pour it ninety": a bare number is the angle
        else:
            return  # "the blue one" is not one degree
        draft.metrics[metric] = amount

    used_pointed: set[float] = set()
    near_words = set(vocab.control.get("near", ())) | {"to"}
    previous = ""
    for tok, cue in zip(tokens, cues, strict=True):
        text = tok.text
        kind = vocab.classify(text)
        after_colour = vocab.classify(previous) is not None and \
            vocab.classify(previous)[0] == "colour"  # type: ignore[index]
        after_near = previous in near_words
        previous = text
        if is_number_word(text) and text not in ("a", "and") and not (
                text == "one" and (after_colour or not number)):
            number.append(text)
            continue
        flush_number(text)
        if text in pronouns:
            p = by_time.get(round(tok.t, 4))
            if p is not None and p.t not in used_pointed:
                used_pointed.add(p.t)
                slots().append(_Slot(object_id=p.object_id, pointed=True))
            continue
        if cue is not None:
            drafts.append(_Draft(cue[0], cue[1], list(pending), {}))
            pending = []
            continue
        if kind is not None and kind[0] == "control" and drafts:
            group = kind[1]
            if group in ("slow", "fast"):
                drafts[-1].metrics["speed"] = group
            elif group in ("left", "right", "away") or (group == "toward_user" and (
                    after_near or text != "me")):  # "for me" is not a direction
                drafts[-1].metrics["direction"] = group
            continue
        if kind is not None and kind[0] == "colour":
            cur = slots()
            if cur and cur[-1].colour is None and cur[-1].cls is None:
                cur[-1].colour = kind[1]
            else:
                cur.append(_Slot(colour=kind[1]))
            continue
        cls = kind[1] if kind is not None and kind[0] == "class" else (
            reader.class_of(text) if kind is None else None)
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
        for s in d.slots:
            if s.object_id is None:
                s.object_id = _resolve_named(s, scene, set())
    return drafts


def steps_from_drafts(drafts: Sequence[_Draft], scene: SceneState, vocab: Vocabulary
                      ) -> tuple[IntentStep, ...] | None:
    """Drafts -> intention steps, by the action's object role (as fusion does).

    An action on the held object that names an object ("bring me THAT cup") first picks it.
    """
    out: list[IntentStep] = []
    for d in drafts:
        action = vocab.actions[d.action]
        role = action.object_role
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
                if role == "grasp":
                    continue  # "get rid of ...": a grasp word without an object adds nothing
                return None
            out.append(IntentStep(d.action, objs[0], params))
        elif role == "area":
            first = scene.get(objs[0]) if objs else None
            area = first.id if first is not None and first.cls != "towel" else None
            out.append(IntentStep(d.action, area, params))
        else:
            if action.needs_held and objs and (not out or out[-1].object_id != objs[0]):
                out.append(IntentStep("pick", objs[0]))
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


def _concepts(tokens: Sequence[str], reader: Reader) -> set[str]:
    """Content words as concepts: "mug" -> class:cup, "give" -> action:pass."""
    vocab = reader.vocab
    pronouns = set(vocab.control.get("pronouns", ()))
    out = set()
    for t in tokens:
        if t in _FILLER or t in pronouns or is_number_word(t):
            continue
        kind = vocab.classify(t)
        cue = reader.action_of(t) if kind is None or kind[0] == "action" else None
        if cue is not None and cue[1] >= 0.8:
            out.add(f"action:{cue[0]}")
        elif kind is not None and kind[0] == "class":
            out.add(f"class:{kind[1]}")
        else:
            out.add(t)
    return out


def _explained(tok: str, cue: tuple[str, float] | None, reader: Reader) -> bool:
    return (cue is not None or tok in _FILLER or reader.vocab.classify(tok) is not None
            or is_number_word(tok) or reader.class_of(tok) is not None)


def _near_miss(tok: str, cue: tuple[str, float] | None, reader: Reader) -> bool:
    """Understood only by a fuzzy match: a low-confidence action, or a class word's lookalike."""
    if cue is not None:
        return cue[1] < 0.8
    return reader.vocab.classify(tok) is None and reader.class_of(tok) is not None


def _noun_as_verb(tokens: Sequence[_Token], i: int, reader: Reader) -> bool:
    """A class word right before "it" or a pronoun may be a verb ("trash it", "bin that")."""
    kind = reader.vocab.classify(tokens[i].text)
    after = tokens[i + 1].text if i + 1 < len(tokens) else ""
    pronouns = set(reader.vocab.control.get("pronouns", ())) | {"it"}
    return i > 0 and kind is not None and kind[0] == "class" and after in pronouns


def build_candidates(sequence: CommandSequence, scene: SceneState, vocab: Vocabulary,
                     data: PromptData, pointed: Sequence[Pointed] = (),
                     reader: Reader | None = None,
                     accept: Callable[[tuple[IntentStep, ...], bool], bool] | None = None,
                     may_reinterpret: Callable[[], bool] = lambda: True,
                     ) -> list[CandidateIntention]:
    """Distinct candidate intentions, most plausible (by heuristic prior) first.

    accept(steps, relaxed) (optional) filters candidates (the planner passes "compiles,
    agrees with the fused command and verifies"; relaxed: a spoken action word may be
    missing because it was reinterpreted). Words that are not understood are tried as each
    action in turn when the command names an object; if nothing is accepted, every action
    word is tried as every other action ("rest it on that plate": rest is not home here),
    unless may_reinterpret() says no (the literal reading was refused as unsafe: "pour it
    at two hundred degrees" must not become "put it").
    """
    reader = reader or Reader(vocab, data)
    rdr: Reader = reader  # narrowed, for the closure below
    pointed = tuple(pointed) or pointed_from_sequence(sequence)
    tokens = _tokens(sequence.transcript)
    out: dict[tuple[tuple[str, str | None], ...], CandidateIntention] = {}
    ok = accept or (lambda steps, relaxed: True)

    def add(steps: tuple[IntentStep, ...] | None, origin: str, prior: float,
            used: Sequence[tuple[str, float] | None] | None = None) -> bool:
        relaxed = origin == "reinterpret"
        if not steps or not ok(steps, relaxed):
            return False
        fit = frame_fit(frame(tokens, cues if used is None else used, rdr), rdr)
        # a spoken value no step can use ("put it there, forty five degrees") argues against
        # the reading as much as a quarter of a sentence frame
        spoken = {k for s in steps for k, v in s.params if _numeric(v)}
        usable = set().union(*(_takes(s.action, vocab) for s in steps))
        prior -= 0.25 * FIT_WEIGHT * len(spoken - usable)
        c = CandidateIntention(steps, origin, prior + FIT_WEIGHT * fit, relaxed)
        old = out.get(c.key)
        if old is not None:
            best, other = (old, c) if old.prior >= c.prior else (c, old)
            merged = _richer(best.steps, other.steps)
            c = dataclasses.replace(best, steps=merged) if merged != best.steps and ok(
                merged, best.reinterpreted) else best
        out[c.key] = c
        return True

    ignored = [t for t in sequence.ignored_words if t not in _FILLER]
    fused_steps: tuple[IntentStep, ...] | None = None
    if sequence.subcommands:
        fused_steps = tuple(IntentStep(s.action, s.object_id, s.metrics)
                            for s in sequence.subcommands)
    cues = token_cues(tokens, reader)
    unexplained = sum(not _explained(t.text, c, reader) for t, c in zip(tokens, cues, strict=True))
    drafts = read_drafts(tokens, cues, pointed, scene, reader)
    doubtful = sum(_near_miss(t.text, c, reader) for t, c in zip(tokens, cues, strict=True))
    unclear = unexplained + doubtful  # words a literal reading ignores or only guesses at
    reading = steps_from_drafts(drafts, scene, vocab) if drafts else None
    if fused_steps is not None:
        if reading is not None and [(s.action, s.object_id) for s in fused_steps] == [
                (s.action, s.object_id) for s in reading]:
            # the same reading: fusion's metrics, but numbers as the careful reading found
            # them ("the blue one" is not one degree, "red one sixty" is sixty)
            fused_steps = tuple(
                IntentStep(f.action, f.object_id, tuple(sorted(
                    [(k, v) for k, v in f.params if not _numeric(v)]
                    + [(k, v) for k, v in r.params if _numeric(v)])))
                for f, r in zip(fused_steps, reading, strict=True))
        clean = sequence.status.value == "complete" and not ignored
        add(fused_steps, "fusion", (0.9 if clean else 0.5) - 0.1 * FIT_WEIGHT * unclear)
    if drafts:
        conf = min(d.confidence for d in drafts)
        add(reading, "reading", 0.45 + 0.4 * conf - 0.1 * FIT_WEIGHT * unclear)
    said = _concepts([t.text for t in tokens], reader)
    for ex in data.examples:
        if not ex.steps:
            continue
        theirs = _concepts(list(split_tokens(ex.say)), reader)
        sim = len(said & theirs) / max(1, len(said | theirs))
        # a task is recognised by its objects ("cereal and milk in this bowl"); a plain
        # example is relevant only when it shares more than the objects' classes
        if sim >= 0.25 and (ex.task or any(not c.startswith("class:") for c in said & theirs)):
            add(_with_metrics(instantiate_example(ex, pointed, scene, vocab), drafts),
                f"example:{ex.say}", 0.2 + (0.75 if ex.task else 0.5) * sim)
    grounded = bool(pointed) or any(s.object_id or s.cls == "table"
                                    for d in drafts for s in d.slots) or "class:table" in said
    if grounded and unclear:
        _enumerate(tokens, cues, pointed, scene, reader, add, reinterpret=False)
    # reinterpreting a spoken action word needs an object shown or named, not just "table"
    # ("'); DROP TABLE records" must not become "clean the table")
    anchored = bool(pointed) or any(s.object_id for d in drafts for s in d.slots)
    if anchored and not out and may_reinterpret():
        _enumerate(tokens, cues, pointed, scene, reader, add, reinterpret=True)
    return sorted(out.values(), key=lambda c: -c.prior)


def _enumerate(tokens: Sequence[_Token], cues: Sequence[tuple[str, float] | None],
               pointed: Sequence[Pointed], scene: SceneState, reader: Reader,
               add: Callable[[tuple[IntentStep, ...] | None, str, float,
                              Sequence[tuple[str, float] | None]], bool],
               *, reinterpret: bool) -> None:
    """Repair: take 1, then 2 not-understood words (and, if reinterpret, action words) as
    other actions; each change costs (Occam), so 2 changes win only where they fit an example
    better. Reinterpretation stops at the fewest changes that give an accepted reading."""
    vocab = reader.vocab
    # words not understood, and words understood only by a near-miss spelling ("leave" is
    # near "lift", "toss" near "towel"): those may be the unknown word for another action
    positions = [i for i, (t, c) in enumerate(zip(tokens, cues, strict=True))
                 if not _explained(t.text, c, reader) or _near_miss(t.text, c, reader)
                 or _noun_as_verb(tokens, i, reader)]
    if reinterpret:
        positions += [i for i, c in enumerate(cues) if c is not None]
    positions = sorted(positions)[:4]
    guessable = [a for a, spec in vocab.actions.items()
                 if spec.object_role != "none" or spec.needs_held]
    origin = "reinterpret" if reinterpret else "guess"
    tried = 0
    for k in range(1, min(2, len(positions)) + 1):
        found = False
        for subset in itertools.combinations(positions, k):
            alts = [[a for a in guessable if cues[i] is None or cues[i][0] != a]  # type: ignore[index]
                    for i in subset]
            for combo in itertools.product(*alts):
                tried += 1
                if tried > MAX_COMBINATIONS:
                    return
                trial = list(cues)
                for i, action in zip(subset, combo, strict=True):
                    trial[i] = (action, 0.2)
                drafts = read_drafts(tokens, trial, pointed, scene, reader)
                steps = steps_from_drafts(drafts, scene, vocab) if drafts else None
                # Occam: each word read as an action it does not say costs a tenth of a frame
                found |= add(steps, origin, 0.3 * 0.2**k - 0.1 * FIT_WEIGHT * k, trial)
        if found and reinterpret:
            return


def _with_metrics(steps: tuple[IntentStep, ...] | None, drafts: Sequence[_Draft]
                  ) -> tuple[IntentStep, ...] | None:
    """Metrics the person spoke stay with the action they were spoken for."""
    if steps is None:
        return None
    pool = [(d.action, d.metrics) for d in drafts if d.metrics]
    out = []
    for step in steps:
        params = step.params
        for i, (action, metrics) in enumerate(pool):
            if action == step.action:
                params = tuple(sorted({**dict(step.params), **metrics}.items()))
                pool.pop(i)
                break
        out.append(IntentStep(step.action, step.object_id, params))
    return tuple(out)


def _takes(action: str, vocab: Vocabulary) -> frozenset[str]:
    """The metrics an action uses (ActionDefinition.takes)."""
    return vocab.actions[action].takes


def _richer(kept: tuple[IntentStep, ...], other: tuple[IntentStep, ...]
            ) -> tuple[IntentStep, ...]:
    """Two readings with the same steps: keep the spoken values either found ("spill this
    cup into that cup forty five degrees": the example has no angle, the guess has)."""
    return tuple(IntentStep(a.action, a.object_id, tuple(sorted({**dict(b.params),
                                                                 **dict(a.params)}.items())))
                 for a, b in zip(kept, other, strict=True))


def _numeric(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
