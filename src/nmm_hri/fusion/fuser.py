"""Command fusion: a time-ordered stream of words and pointing rays -> C = {C1, ..., omega}.

An action word opens a sub-command. Within it, a pronoun, a class word or a colour word
fills an object *slot*; the pronoun's time selects the rays used to choose the object
(Eq. 1), the class and colour restrict the candidates. A second slot in a "target"
action ("pour THIS cup into THAT bowl") splits off an implicit pick; in a "contact" action
("push this plate near THAT bowl") it is the reference. Slots are resolved when the
sequence closes, so rays seen shortly after the pronoun still count.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.messages import (
    Candidate,
    CommandSequence,
    FusionStatus,
    ParamValue,
    PointedAt,
    PointingRay,
    SceneObject,
    Skeleton,
    SubCommand,
    Word,
)
from nmm_hri.understanding import Lexicon, Reading, Token, default_lexicon, understand
from nmm_hri.vocabulary import (
    ORDINAL_INDEX,
    UNIT_METRIC,
    ActionDefinition,
    Vocabulary,
    default_vocabulary,
    metric_value,
    split_tokens,
)

_DIRECTION_GROUPS = ("left", "right", "away", "toward_user")
# how often a driver should poll(now) while listening: a pause's end is found this much late
# at worst, and a poll that does not close costs microseconds
POLL_TICK_S = 0.02
# a last word that cannot end a command: the speaker is still going ("pass me the...")
_CONTINUING = frozenset(("the", "a", "an", "into", "in", "on", "onto", "to", "of", "my", "and",
                         "then", "er", "erm", "um", "umm", "uh", "uhm", "that's", "is", "with",
                         "from", "next", "by", "sorry", "no", "wait", "actually", "mean"))
# words that pick one of several alike objects by its place from the user's left (-y):
# "the leftmost cup", "the second cup from the right", "the middle bowl"
_ORDINALS = {**ORDINAL_INDEX, "leftmost": 0, "rightmost": 0, "middle": None}


_NP_KINDS = frozenset(("pronoun", "colour", "class", "one", "ordinal", "superlative"))
# what to ask when the speaker left a part open (understanding's "open" tokens)
_OPEN_QUESTIONS = {"place": "you took the place back: where should it go?",
                   "where": "where should it go?",
                   "repeat": "the same again with which object?"}

# where the person is assumed to be when no ray says (across the table from the robot)
PERSON_XY_DEFAULT = (1.05, 0.0)
RELATION_MARGIN_M = 0.02  # "behind the bottle" must be this much farther
NEAREST_MARGIN_M = 0.05  # the nearest must beat the next by this much, else ask
SIZE_MARGIN_M = 0.02  # "the bigger bowl": wider by this much, else ask
ORDER_MARGIN_M = 0.04  # "the leftmost cup": this much further left than the next, else ask


@dataclass(frozen=True)
class FusionConfig:
    ray_window_before_s: float = 0.3  # rays this long before the pronoun starts count
    ray_window_after_s: float = 0.6  # ... and this long after it ends (the arm lags speech)
    hold_extend_s: float = 0.8  # the window grows this much each side while the arm holds
    hold_cone_deg: float = 8.0  # ... i.e. while rays stay this close to the window's median
    max_distance_m: float = 0.20  # farther than this from every ray: "pointed at nothing"
    min_separation: float = 0.5  # best must beat the runner-up by this many standard errors
    conflict_distance_m: float = 0.06  # words' object this far off a ray that is on another
    pause_s: float = 1.5  # silence that ends a complete command to which more may attach
    # Silence that ends a complete command to which nothing more can attach ("home", a
    # throw, a push with its direction, a pour with its angle). The simulated participants
    # pause 0.2-0.6 s between fragments, but inside a command that pause comes where more is
    # needed (before the object, the target, the angle), which keeps the long pause. 0.4 s
    # is their median pause and leaves ~100 ms of the 500 ms end-of-speech-to-motion budget
    # for processing; a new step ("... then pick") after a longer pause is not part of this
    # command (this fuser keeps it as ignored; the runtime begins the next command with it).
    short_pause_s: float = 0.4
    arm: str = "right"  # which forearm points: right, left, or either (the raised one)
    # Longer than this is no command (the longest hand-written ones run ~50 words): the
    # robot asks for one at a time. It also bounds the work of reading again after every
    # word, which grows with the square of the length.
    max_words: int = 120


_OPPOSITE = {"left": "right", "right": "left", "away": "toward_user", "toward_user": "away"}
# "move it over here" slides it (a push); "bung it over here" lifts it and brings it
_SLIDING_VERBS = frozenset(("move", "slide", "shift", "push", "nudge", "scoot", "budge", "drag"))
# "chuck it in the yellow bowl" puts the thing itself in ("dump it in" pours it out)
_TOSSING_VERBS = frozenset(("chuck", "throw", "toss", "lob", "bung", "fling"))


@dataclass
class _Slot:
    pronoun: str | None = None
    t_start: float | None = None
    t_end: float | None = None
    cls: str | None = None
    colour: str | None = None
    order: str | None = None  # an ordinal word, counted from the left unless from_right
    from_right: bool = False
    head: bool = False  # "one" closed the phrase ("the blue one")
    superlative: str | None = None  # closest_user, farthest_user, biggest, smallest
    relation: str | None = None  # near, behind, front, left_of, right_of ...
    landmark: _Slot | None = None  # ... the object it is relative to
    landmark2: _Slot | None = None  # "between the box and the cup": the second one
    noun_t: tuple[float, float] | None = None  # when the noun was said (pointing, no pronoun)
    one_cls: str | None = None  # "the blue one": the class said last before it
    after_prep: bool = False  # "into the bowl": said after a preposition (a target)

    @property
    def said(self) -> bool:
        return bool(self.pronoun or self.cls or self.colour or self.order or self.superlative
                    or self.head or (self.relation and self.landmark is not None
                                     and self.landmark.said))  # "the thing behind the plate"


@dataclass
class _Draft:
    action: str
    slots: list[_Slot] = field(default_factory=list)
    metrics: dict[str, ParamValue] = field(default_factory=dict)
    words: list[str] = field(default_factory=list)
    near: bool = False
    it: bool = False  # "it" was said: the held (or last-named) object takes part
    place_back: bool = False  # "... stick the red cup on it / in there": a place said before
    taken_back: str = ""  # "on the plate - no, on the - I don't know": the place is open
    open_place: bool = False  # the words end on "in the...": where it goes is not said
    back: bool = False  # "put the bottle back": where it came from
    quantities: list[str] = field(default_factory=list)  # size words, read by the action
    quantity_words: dict[str, str] = field(default_factory=dict)  # ... as said ("a drop")
    measure_words: dict[str, str] = field(default_factory=dict)  # metric -> "16 centimetres"
    again_of: _Draft | None = None  # ellipsis: "... and the blue one": the step it repeats
    after_connector: bool = False  # opened after "and" / "then"
    said: str = ""  # the words its action was read from, as repaired ("full up" -> "fill up")
    pre: _Slot | None = None  # an object said before the action ("the red cup, pick it up")
    to_here: bool = False  # "... over here": towards the person, said as a place


def _verb_said(draft: _Draft) -> str:
    """The first word the draft's action was read from ("chuck" of "chuck it in")."""
    return next(iter(split_tokens(draft.said)), "")


@dataclass(frozen=True)
class _Resolved:
    object_id: str | None
    candidates: tuple[Candidate, ...]
    problem: str  # empty when resolved


class CommandFuser:
    """Streaming fusion. Feed words and rays in time order; poll() or finish() for C."""

    def __init__(
        self,
        objects: Sequence[SceneObject],
        vocabulary: Vocabulary | None = None,
        config: FusionConfig | None = None,
        lexicon: Lexicon | None = None,
        holding: str | None = None,
    ) -> None:
        self.objects = tuple(objects)
        self.holding = holding  # what the gripper holds when the command starts
        self.vocab = vocabulary or default_vocabulary()
        self.lexicon = lexicon or default_lexicon()
        self.config = config or FusionConfig()
        self._rays: list[PointingRay] = []
        self._taps: list[tuple[float, str]] = []  # (t, object id) chosen on a screen
        self._tap_for: dict[int, str] = {}  # id(slot) -> tapped object, set when closing
        self._slot_choice: dict[float, str] = {}  # pronoun start -> object a slot chose
        self._ray_times: list[float] = []
        self._transcript: list[Word] = []
        self._ignored: list[str] = []
        self._closed: CommandSequence | None = None
        self._last_word_t: float | None = None
        self.reading: Reading = Reading(())
        # id() of the slots the draft being resolved used, and of those it left out on purpose
        self._used: set[int] = set()
        self._dropped: set[int] = set()
        self._previous: _Draft | None = None  # the draft resolved before this one
        self._previous_target: str | None = None  # ... and the place its steps used
        self._last_place: _Slot | None = None  # ... and the last place a step named
        self._place_filled = False  # the draft being resolved took that place
        self._reset()

    def _reset(self) -> None:
        """Forget the structure built from the words (they are read again as a whole)."""
        self._pronouns: list[tuple[str, float, float]] = []  # every pronoun heard
        self._drafts: list[_Draft] = []
        self._pre_slot: _Slot | None = None  # a deictic spoken before any action
        self._last_kind: str | None = None
        self._after_connector = False
        self._in_landmark: _Slot | None = None  # a relation's landmark being said
        self._prev_kind: str | None = None  # the kind of the token before this one
        self._after_prep = False  # "this on the plate": the next noun is another object
        self._last_cls: str | None = None
        self._chosen: list[str] = []  # objects earlier steps chose ("the other bowl")
        self._index = 0  # the token being read
        self._pre_mode = False  # an object said after "then", before its own action
        # said before any action ("twelve centimetres to my left, the rubbish, push it")
        self._pending: list[tuple[str, Word]] = []
        self._pending_quantities: list[tuple[str, Word, str]] = []
        self._pending_amounts: list[Token] = []

    # ------------------------------------------------------------------ input
    def add_ray(self, ray: PointingRay) -> None:
        if self.config.arm != "either" and ray.arm != self.config.arm:
            return  # the other arm: not the one that points
        i = bisect.bisect_right(self._ray_times, ray.t)
        self._ray_times.insert(i, ray.t)
        self._rays.insert(i, ray)

    def add_selection(self, object_id: str, t: float) -> None:
        """A deictic selection made another way (tapping the object on the camera view).

        Taps are matched to pronouns in order: the first tap is "this", the next "that"."""
        self._taps.append((t, object_id))
        self._taps.sort()

    def add_skeleton(self, skeleton: Skeleton) -> None:
        """Derive the forearm ray (elbow -> wrist) of the configured arm, if both are seen
        ("either": of the arm whose wrist is higher, the one raised to point)."""
        arm = self.config.arm
        if arm == "either":
            arm = raised_arm(skeleton)
        ray = forearm_ray(skeleton, arm)
        if ray is not None:
            self.add_ray(ray)

    def add_word(self, word: Word) -> None:
        self._transcript.append(word)
        if self._closed is not None:
            self._ignored.append(word.text)
            return
        self._last_word_t = word.t_end
        if len(self._transcript) > self.config.max_words:
            self._closed = CommandSequence(
                (), FusionStatus.CLARIFY, closed_by="length",
                reason=f"that was more than {self.config.max_words} words, too long for one "
                       f"command: please tell me one step at a time",
                transcript=tuple(self._transcript), ignored_words=tuple(self._ignored))
            return
        self._reread()

    def _reread(self) -> None:
        """Read the whole utterance again (a later "sorry, the blue one" changes what came
        before) and rebuild the sub-commands from its tokens."""
        self.reading = understand(self._transcript, self.objects, self.vocab, self.lexicon)
        self._reset()
        if self.reading.stopped:
            self._closed = self._cancelled("stop", "you said stop")
            return
        for k, token in enumerate(self.reading.tokens):
            self._index = k
            self._token(token)
            if self._closed is not None:
                return

    def poll(self, now: float) -> CommandSequence | None:
        """The closed sequence, if "finish", "stop" or a pause after a complete intention
        (pause_needed() long), or a cancel followed by a pause."""
        if self._closed is not None:
            return self._closed
        if self._last_word_t is not None and now - self._last_word_t >= self.pause_needed():
            if self.reading.cancelled or self.reading.danger:
                self._closed = self._build("pause")
                return self._closed
            if not self._drafts:
                return None
            result = self._build("pause")
            if result.status is FusionStatus.COMPLETE:
                self._closed = result
                return result
        return None

    @property
    def closed(self) -> bool:
        return self._closed is not None

    @property
    def last_word_t(self) -> float | None:
        """When the last word heard ended (None before any)."""
        return self._last_word_t

    def pause_needed(self) -> float:
        """The silence after the last word that ends the command as it stands: the short
        pause when nothing more can attach to its last step, else the long one."""
        if self._open_ended():
            return self.config.pause_s
        return min(self.config.short_pause_s, self.config.pause_s)

    def _open_ended(self) -> bool:
        """More is likely: a connector or a repair last, a number without its unit yet, or a
        last step with an open optional slot (a pick usually continues, a pour may get its
        angle, a push its direction)."""
        if self.reading.cancelled:
            return True  # "no, cancel that - just pass me the bottle": a new command may follow
        said = split_tokens(self._transcript[-1].text) if self._transcript else []
        if said and said[-1] in _CONTINUING:
            return True  # "I need the..." trails off: more is coming
        if self._transcript and self._transcript[-1].text.rstrip().endswith(
                (",", "...", "…", "-", ";")):
            return True  # the recogniser heard the voice trail off or pause mid-sentence
        last = self.reading.tokens[-1] if self.reading.tokens else None
        if not self._drafts or self._after_connector or (
                last is not None and last.kind == "amount" and last.unit is None
                and (last.value.split()[-1] in ("twenty", "thirty", "forty", "fifty", "sixty",
                                                "seventy", "eighty", "ninety", "hundred")
                     or last.value.split()[-1].isdigit())):
            return True  # ("at 60": the recogniser writes digits; a unit or a fix may follow)
        draft = self._drafts[-1]
        action = self.vocab.actions[draft.action]
        role = action.object_role
        if role == "grasp":
            return True
        if action.needs_held and not draft.slots and not draft.it and self.holding is None \
                and draft.pre is None and not any(
                d.action == "pick" or d.slots for d in self._drafts[:-1]):
            return True  # "he wants the, um... Dad, which one?": what to hand is still coming
        if role == "contact":
            return not (draft.near or "direction" in draft.metrics or len(draft.slots) >= 2)
        if role == "target" and not draft.slots:
            return True
        if role == "target" and len(draft.slots) == 1 and not draft.it and not draft.back and \
                not draft.slots[0].after_prep and self.holding is None and not any(
                d.action == "pick" for d in self._drafts[:-1]):
            return True  # "put that ... there": the thing said, where it goes still coming
        # the action's main metric (a pour's angle, a wipe's passes) not said yet
        main = next((m for m in UNIT_METRIC.values() if m in action.defaults), None)
        return main is not None and main not in draft.metrics

    def finish(self) -> CommandSequence:
        """End of input: close whatever was said."""
        if self._closed is None:
            self._closed = self._build("end")
        # words heard after closing are kept in the record, marked ignored
        return dataclasses.replace(self._closed, transcript=tuple(self._transcript),
                                   ignored_words=tuple(self._ignored))

    def _cancelled(self, closed_by: str, reason: str) -> CommandSequence:
        return CommandSequence(subcommands=(), status=FusionStatus.CANCELLED, reason=reason,
                               closed_by=closed_by, transcript=tuple(self._transcript),
                               ignored_words=tuple(self._ignored))

    # ------------------------------------------------------------------ tokens
    def _token(self, tok: Token) -> None:
        kind, value, word = tok.kind, tok.value, tok.word
        self._prev_kind = self._last_kind
        after_connector = self._after_connector  # (as it was before this token)
        if kind == "it" and self._it_is_pointed(word):
            kind, value = "pronoun", "it"  # "slide it towards me" while pointing at it
        if kind == "prep":
            self._after_prep = True
            self._in_landmark = None  # "the cup next to the towel, on the plate"
            self._last_kind = kind
            ahead = self.reading.tokens[self._index + 1:self._index + 2]
            if self._drafts and (not ahead or ahead[0].kind not in _NP_KINDS | {"it"}):
                self._drafts[-1].open_place = True  # "put the blue cup in the..."
            return
        landmark = self._in_landmark
        # "next to the big bowl": a size or place word before the landmark's noun is its own
        noun_next = any(t.kind in ("class", "colour") for t in self.reading.tokens[
            self._index + 1:self._index + 2])
        in_landmark = landmark is not None and (
            kind in ("colour", "class", "one", "pronoun") or (
                kind in ("superlative", "ordinal") and landmark.cls is None
                and not landmark.head and noun_next))  # (not "by the right corner")
        if not in_landmark:
            self._in_landmark = None
        if kind == "connector":
            self._after_connector = True
            self._after_prep = False  # ("pour the milk in after it")
            self._last_kind = kind
            return
        np_start = kind in ("pronoun", "colour", "class", "ordinal", "superlative", "one") and (
            self._last_kind not in ("pronoun", "colour", "class", "ordinal", "superlative",
                                    "relation", "one"))
        if (np_start or kind in ("quantity", "amount")) and self._after_connector \
                and self._drafts and self._action_ahead():
            self._pre_mode = True  # "..., then the red cup goes on it": not an ellipsis
        elif ((np_start or kind in ("quantity", "amount")) and self._after_connector
                and self._drafts and self._saturated()) or (
                    kind in _NP_KINDS and self._listed_step()):
            # ellipsis: "... and the blue cup in the yellow one" repeats the last action (not
            # a putting back: "pour the cereal in, put the box back, then the milk")
            previous = next((d for d in reversed(self._drafts) if not d.back
                             and d.action != "put_down"), self._drafts[-1])
            self._drafts.append(_Draft(action=previous.action, words=["(again)"],
                                       again_of=previous, after_connector=True))
            self._after_connector = False
        if kind not in ("connector",):
            self._after_connector = self._after_connector and kind not in (
                "action", "pronoun", "colour", "class", "ordinal", "superlative")
        self._last_kind = kind
        if landmark is not None and in_landmark:
            self._fill_landmark(landmark, tok)
            if kind == "class":
                self._last_cls = value
            return
        if kind == "action":
            wish = self._drafts[-1] if self._drafts else None
            opened = _Draft(action=value, words=[word.text], said=tok.said or word.text,
                            after_connector=self._after_connector)
            step = []
            for later in self.reading.tokens[self._index + 1:]:
                if later.kind in ("connector", "action"):
                    break
                step.append(later)
            own = sum(1 for n, t in enumerate(step) if t.kind in ("class", "one") or (
                t.kind == "pronoun" and (n + 1 == len(step)
                                         or step[n + 1].kind not in ("class", "one"))))
            frames = not after_connector or (value != "home" and (
                any(t.kind == "it" for t in step) or own <= 1))
            # ("fetch this cup and place it on the plate": a fetch for a put is a pick;
            # "pass me the box, then the milk, then home": two hand-overs and a rest;
            # "bring me the cup and set it down": the hand-over, set down by the person)
            if wish is not None and frames and wish.action == "pass" \
                    and value not in ("pass", "put_down") and any(s.said for s in wish.slots):
                # "I need the cup poured into the bowl": the wish frames the step
                self._drafts.pop()
                opened.slots, opened.metrics = wish.slots, wish.metrics
            self._drafts.append(opened)
            self._after_connector = False
            self._after_prep = False  # ("it's got dregs in, tip out the cup")
            self._pre_mode = False
            for group, said in self._pending:
                self._control(group, said)
            for name, said, text in self._pending_quantities:
                self._quantity(name, said, text)
            for amount in self._pending_amounts:
                self._amount(amount)
            self._pending, self._pending_quantities, self._pending_amounts = [], [], []
            if self._pre_slot is not None:
                self._drafts[-1].slots.append(self._pre_slot)
                self._drafts[-1].pre = self._pre_slot
                self._pre_slot = None
        elif kind == "class":
            slot = self._slot_for("cls")
            slot.cls = value
            slot.noun_t = (word.t_start, word.t_end)
            self._last_cls = value
            self._note(word.text)
        elif kind == "colour":
            slot = self._slot_for("colour")
            slot.colour = value
            if slot.noun_t is None:
                slot.noun_t = (word.t_start, word.t_end)
            self._note(word.text)
        elif kind == "one":
            slot = self._slot_for("cls")
            slot.head = True
            slot.one_cls = self._last_cls
            if slot.noun_t is None:
                slot.noun_t = (word.t_start, word.t_end)
        elif kind == "pronoun":
            self._pronoun(value, word)
        elif kind == "ordinal":
            slot = self._place_slot(has_other=lambda s: s.superlative is not None
                                    and s.order is None)
            slot.order, slot.from_right = value, value == "rightmost"
            self._note(word.text)
        elif kind == "superlative":
            slot = self._place_slot(has_other=lambda s: s.order is not None
                                    and s.superlative is None)
            slot.superlative = value
            self._note(word.text)
        elif kind == "relation" and value == "and_between":
            slots = self._current_slots() if not self._before_step else (
                [self._pre_slot] if self._pre_slot is not None else [])
            if slots and slots[-1].relation == "between":
                slots[-1].landmark2 = _Slot()  # "between the box and the cup"
                self._in_landmark = slots[-1].landmark2
        elif kind == "relation":
            self._relation(value, word)
        elif kind == "quantity":
            self._quantity(value, word, tok.said)
        elif kind == "amount":
            self._amount(tok)
        elif kind == "it":
            if self._drafts:
                self._drafts[-1].it = True
                self._drafts[-1].place_back |= self._after_prep
                self._after_prep = False
        elif kind == "control":
            self._control(value, word)
            if value == "toward_user" and self._drafts and \
                    split_tokens(tok.said or word.text)[-1:] == ["here"]:
                self._drafts[-1].to_here = True  # "bung it over here"
        elif kind == "open" and self._drafts:
            self._drafts[-1].taken_back = value

    @property
    def _before_step(self) -> bool:
        """What is said now belongs to an action still to come: nothing has one yet, or
        after "then" the object comes first ("then the red cup goes on it")."""
        return not self._drafts or self._pre_mode

    def _action_ahead(self) -> bool:
        """An action word comes later in this step (before the next "and" / "then")."""
        for tok in self.reading.tokens[self._index + 1:]:
            if tok.kind == "connector":
                return False
            if tok.kind == "action":
                action = self.vocab.actions[tok.value]
                # ("then the green one, finally go back home": home takes no object)
                return action.object_role != "none" or action.needs_held
        return False

    def _listed_step(self) -> bool:
        """"left cup on the plate, right cup in the small bowl": after a pause in the words,
        a new object with a place of its own is the same (complete) action again."""
        tokens, k = self.reading.tokens, self._index
        if k == 0 or not self._drafts or not self._saturated() or \
                self.vocab.actions[self._drafts[-1].action].object_role != "target" or \
                not tokens[k - 1].word.text.rstrip().endswith((",", ";", ".")):
            return False
        ahead = tokens[k:]
        end = next((n for n, t in enumerate(ahead) if t.kind in ("action", "connector",
                                                                  "repair")), len(ahead))
        said = ahead[:end]
        return any(t.kind == "prep" and n + 1 < len(said) and said[n + 1].kind in _NP_KINDS
                   for n, t in enumerate(said))

    def _it_is_pointed(self, word: Word) -> bool:
        """"it" said while pointing, with no object named before it and no other word for
        an object after it in its step ("slide it towards me"; not "put it in that bowl",
        where "that" has the pointing, nor "pick this and throw it")."""
        if any(s.said for d in self._drafts for s in d.slots) or (
                self._pre_slot is not None and self._pre_slot.said):
            return False  # "pick this rubbish and throw it": it is what was named before
        if not self._points_at_something(word.t_start, word.t_end):
            return False
        for tok in self.reading.tokens[self._index + 1:]:
            if tok.kind in ("action", "connector"):
                break
            if tok.kind in ("pronoun", "class", "colour", "one", "ordinal", "superlative"):
                return False
        return True

    def _saturated(self) -> bool:
        """The last step has all the objects its action takes."""
        draft = self._drafts[-1]
        role = self.vocab.actions[draft.action].object_role
        said = [s for s in draft.slots if s.said]
        if draft.action == "put_down":
            return True  # "put it back, then the milk": the milk is a new step
        if role == "target":  # (a repeated step takes the target of the one it repeats)
            return len(said) >= 2 or (len(said) >= 1 and (draft.it or said[-1].after_prep
                                                          or draft.again_of is not None
                                                          or draft.back))
        return len(said) >= 1 and (role in ("grasp", "contact", "area")
                                   or self.vocab.actions[draft.action].needs_held)

    def _fill_landmark(self, landmark: _Slot, tok: Token) -> None:
        if tok.kind == "colour":
            landmark.colour = tok.value
        elif tok.kind == "class":
            landmark.cls = tok.value
        elif tok.kind == "pronoun":
            landmark.pronoun, landmark.t_start, landmark.t_end = (
                tok.value, tok.word.t_start, tok.word.t_end)
            self._pronouns.append((tok.value, tok.word.t_start, tok.word.t_end))
        elif tok.kind == "superlative":
            landmark.superlative = tok.value
        elif tok.kind == "ordinal":
            landmark.order, landmark.from_right = tok.value, tok.value == "rightmost"
        else:
            landmark.head = True
            landmark.one_cls = self._last_cls
        self._in_landmark = landmark

    def _relation(self, relation: str, word: Word) -> None:
        if not self._before_step:
            draft = self._drafts[-1]
            role = self.vocab.actions[draft.action].object_role
            if role == "contact" and relation == "near" and any(s.said for s in draft.slots):
                draft.near = True  # "push the plate next to the bottle": the reference
                draft.words.append(word.text)
                return
        slots = self._current_slots()
        if not slots or not slots[-1].said or (slots[-1].relation is not None and slots[
                -1].landmark is not None and slots[-1].landmark.said):  # (not "by, by the bin")
            if self._before_step:
                slot = self._pre_slot or _Slot()
                self._pre_slot = slot
            else:
                slot = _Slot()
                slots.append(slot)
        else:
            slot = slots[-1]
        slot.relation = relation
        slot.landmark = _Slot()
        self._in_landmark = slot.landmark
        self._note(word.text)

    def _quantity(self, name: str, word: Word, said: str = "") -> None:
        if self._before_step:
            self._pending_quantities.append((name, word, said))
            return
        draft = self._drafts[-1]
        draft.quantities.append(name)  # its metric depends on the action, known at the end
        draft.quantity_words.setdefault(name, said or word.text.strip(",.!?;:-… "))
        draft.words.append(word.text)

    def _note(self, token: str) -> None:
        if not self._before_step:
            self._drafts[-1].words.append(token)

    def _current_slots(self) -> list[_Slot]:
        if not self._before_step:
            return self._drafts[-1].slots
        if self._pre_slot is None:
            self._pre_slot = _Slot()
        return [self._pre_slot]

    def _place_slot(self, has_other: Callable[[_Slot], bool]) -> _Slot:
        """The slot an ordinal or superlative goes to: the last one when it holds the other
        kind of place word just said ("the front cup on my right", "the right-hand cup at
        the front": both describe one cup), else the usual one."""
        slots = self._current_slots()
        if slots and not self._after_prep and has_other(slots[-1]) and self._describes_same():
            return slots[-1]
        return self._slot_for("order")

    def _describes_same(self) -> bool:
        """A place word said now goes with the slot's other place word: right after its
        noun ("the cup at the front on my left") or right after that word ("the left front
        cup", "the cup at the front, on my left")."""
        return self._prev_kind in ("class", "one", "ordinal", "superlative")

    def _slot_for(self, what: str) -> _Slot:
        slots = self._current_slots()
        after_prep, self._after_prep = self._after_prep, False
        if slots and after_prep and slots[-1].said and self._drafts:
            slot = _Slot(after_prep=True)
            slots.append(slot)
            return slot
        if slots and after_prep and not slots[-1].said:
            slots[-1].after_prep = True
        if slots and what == "order" and self._prev_kind in ("class", "one") and \
                slots[-1].order is None and slots[-1].superlative is None:
            return slots[-1]  # "the cup on the left", "the bowl, the big one"
        if slots:
            last = slots[-1]
            closed = last.relation is not None and (last.landmark is None
                                                    or last.landmark.said)
            if not closed:
                if what == "cls" and last.cls is None and not last.head:
                    return last
                if what == "colour" and last.colour is None and last.cls is None \
                        and not last.head:
                    return last
                if what == "order" and last.order is None and last.superlative is None \
                        and last.cls is None and not last.head:
                    return last
                if what == "pronoun" and last.pronoun is None and last.cls is None \
                        and not last.head:
                    return last
        if self._before_step:  # only one slot before an action
            assert self._pre_slot is not None
            return self._pre_slot
        slot = _Slot(after_prep=after_prep)
        slots.append(slot)
        return slot

    def _pronoun(self, token: str, word: Word) -> None:
        pre = self._pre_slot
        if token in ("there", "here") and self._before_step and pre is not None and (
                pre.cls or pre.colour) and self._prev_kind in ("class", "colour", "one"):
            # "the rubbish there, would you throw it away": where it is, not where it goes
            if pre.pronoun is None:
                pre.pronoun, pre.t_start, pre.t_end = token, word.t_start, word.t_end
                self._pronouns.append((token, word.t_start, word.t_end))
            return
        slot = self._slot_for("pronoun")
        slot.pronoun, slot.t_start, slot.t_end = token, word.t_start, word.t_end
        if token in ("there", "here"):
            slot.after_prep = True  # a place: where something goes ("dump it there")
        self._pronouns.append((token, word.t_start, word.t_end))
        self._note(token)

    def _control(self, group: str, word: Word) -> None:
        token = word.text
        if group == "finish":
            self._note(token)
            self._closed = self._build("finish")
            return
        if group in ("from_left", "from_right") and not self._drafts and self._pre_slot:
            self._pre_slot.from_right = group == "from_right"  # "second thing from the right"
            return
        if self._before_step:
            if group in _DIRECTION_GROUPS or group in ("slow", "fast", "near"):
                self._pending.append((group, word))  # "to my left, the rubbish, push it"
            else:
                self._ignored.append(token)
            return
        draft = self._drafts[-1]
        if group == "toward_user" and token.lower().strip(",.!?") == "me" and not (
                draft.action == "push" and token.rstrip().endswith((".", "!"))):
            return  # "me" alone is who it is for, not a direction ("Push. Me." is one)
        role = self.vocab.actions[draft.action].object_role
        last = draft.slots[-1] if draft.slots else None
        if group in ("from_left", "from_right", "left", "right") and last is not None and \
                last.order in ("first", "second", "third", "fourth", "fifth", "sixth"):
            last.from_right = group in ("right", "from_right")  # "... from the right"
            draft.words.append(token)
            return
        if group == "opposite":  # "..., and the red one the other way"
            for later in self.reading.tokens[self._index + 1:]:
                if later.kind in ("action", "connector"):
                    break
                if later.kind == "control" and later.value in _DIRECTION_GROUPS:
                    return  # "... the other way, I mean towards me": said outright
            before = draft if "direction" in draft.metrics else draft.again_of or (
                self._drafts[-2] if len(self._drafts) > 1 else None)  # ("left, the other way")
            said = before.metrics.get("direction") if before is not None else None
            if isinstance(said, str) and said in _OPPOSITE:
                draft.metrics["direction"] = _OPPOSITE[said]
                draft.words.append(token)
            return
        if group in ("slow", "fast"):
            draft.metrics["speed"] = group
        elif group == "near":
            draft.near = True
        elif group in _DIRECTION_GROUPS and (role == "contact" or (role == "target" and
                                             "angle_deg" not in self.vocab.actions[
                                                 draft.action].defaults)):
            draft.metrics["direction"] = group  # a put with a direction becomes a push
            # "move it back away from me": a direction said after "back" is where it goes
            draft.back = word.text.lower().strip(",.!?") == "back"
        else:
            return
        draft.words.append(token)

    def _amount(self, tok: Token) -> None:
        """A number: the metric of its unit, or the action's main metric."""
        assert tok.amount is not None
        if self._before_step:
            self._pending_amounts.append(tok)
            return
        draft = self._drafts[-1]
        unit_group = tok.unit
        if unit_group is None:  # a bare number: the action's main metric
            defaults = self.vocab.actions[draft.action].defaults
            unit_group = next(
                (g for g, m in UNIT_METRIC.items() if m in defaults), None
            )
        if unit_group is None:
            self._ignored.append(tok.value)
            return
        metric, value = metric_value(unit_group, tok.amount)
        draft.metrics[metric] = value
        draft.measure_words.setdefault(metric, f"{tok.value} {tok.unit or ''}".strip())
        draft.words.append(tok.value)

    # ------------------------------------------------------------------ closing
    def _build(self, closed_by: str) -> CommandSequence:
        if self.reading.danger:
            return CommandSequence(
                (), FusionStatus.REJECTED, closed_by=closed_by,
                reason=(f"I won't do that: '{self.reading.danger}' could hurt someone or break "
                        "something. I can put things in the bin or hand them to you."),
                transcript=tuple(self._transcript), ignored_words=tuple(self._ignored))
        if self.reading.cancelled:
            return self._cancelled("cancel", f"you cancelled the command "
                                             f"('{self.reading.cancelled}')")
        pronoun_slots = sorted(
            (s for d in self._drafts for s in d.slots if s.pronoun is not None),
            key=lambda s: s.t_start or 0.0)
        self._tap_for = {id(s): obj for s, (_, obj) in zip(pronoun_slots, self._taps,
                                                           strict=False)}
        subs: list[SubCommand] = []
        problems: list[tuple[str, tuple[Candidate, ...]]] = []
        previous_grasp: str | None = None
        last_step: list[tuple[str, str | None, tuple[tuple[str, ParamValue], ...]]] = []
        self._chosen = []
        self._previous = None
        self._previous_target = None
        self._last_place = None
        wiped: str | None = None  # the object the step before wiped
        for draft in self._drafts:
            resolved = self._place_once(self._accounted(draft, previous_grasp))
            if wiped is not None and draft.it and self.vocab.actions[draft.action].needs_held \
                    and resolved and resolved[0][0].action == draft.action and \
                    resolved[0][0].object_id is None and previous_grasp != wiped:
                # "wipe the plate and then pass it to me": "it" is the plate, not the towel
                obj = next(o for o in self.objects if o.id == wiped)
                pick = SubCommand(action="pick", cls=obj.cls, colour=obj.colour,
                                  object_id=wiped, words=("(implicit)",))
                resolved = [(pick, "", ()), *resolved]
            wiped = next((sub.object_id for sub, _, _ in resolved if sub.object_id and
                          self.vocab.actions[sub.action].object_role == "area"), None)
            self._previous = draft
            self._previous_target = next(
                (sub.object_id for sub, _, _ in reversed(resolved) if sub.object_id and
                 self.vocab.actions[sub.action].object_role == "target"), None)
            self._last_place = next((s for s in reversed(draft.slots) if s.after_prep and
                                     s.said), self._last_place)
            self._chosen.extend(sub.object_id for sub, _, _ in resolved if sub.object_id)
            step = [(sub.action, sub.object_id, sub.metrics) for sub, _, _ in resolved]
            picked_before = {s[1] for s in last_step if s[0] == "pick"}
            if (step and last_step and step[-1] == last_step[-1] and not draft.after_connector
                    and not draft.again_of and all(s[0] == "pick" and s[1] in picked_before
                                                   for s in step[:-1])):
                continue  # said twice ("throw the rubbish, throw the rubbish away")
            if step and step == last_step and draft.again_of is not None and step[0][1]:
                continue  # "... the white cup, the white one, in the bowl": said again
            last_step = step
            for sub, problem, cands in resolved:
                subs.append(sub)
                if problem:
                    problems.append((problem, cands))
                if sub.action == "pick" and sub.object_id:
                    previous_grasp = sub.object_id
        subs = self._without_tool_picks(subs)
        half = len(subs) // 2
        said = {t for w in self._transcript for t in split_tokens(w.text)}  # every word heard
        if half >= 2 and len(subs) == 2 * half and not said & {"again", "twice", "more"} and \
                [(s.action, s.object_id, s.metrics) for s in subs[:half]] == [
                    (s.action, s.object_id, s.metrics) for s in subs[half:]]:
            subs = subs[:half]  # "pick up the cup and put it on the plate... did I say that
            # already? pick up the cup and put it on the plate": the command said twice
        # "bring that over to me and set it down": the hand-over sets it down itself (not
        # "hand it to me, then put it back": that asks for something else)
        said_back = "back" in said
        subs = [sub for k, sub in enumerate(subs) if not (
            k > 0 and sub.action == "put_down" and sub.object_id is None and not said_back
            and subs[k - 1].action == "pass")]
        common = dict(closed_by=closed_by, transcript=tuple(self._transcript),
                      ignored_words=tuple(self._ignored), pointed=self._pointed(),
                      guessed=self.reading.guessed)
        if not subs:
            heard = " ".join(w.text for w in self._transcript) or "nothing"
            unknown = "".join(f" ('{w}' is not a word I know)" for w in self.reading.unknown[:1])
            return CommandSequence((), FusionStatus.CLARIFY,
                                   reason=f"I did not hear an action I know in: {heard!r}"
                                          f"{unknown}",
                                   **common)  # type: ignore[arg-type]
        if self.reading.left_open:
            return CommandSequence(tuple(subs), FusionStatus.CLARIFY,
                                   reason=f"you said '{self.reading.left_open}' at the end: "
                                          f"what should I do instead?",
                                   **common)  # type: ignore[arg-type]
        if self.reading.unknown:
            return CommandSequence(tuple(subs), FusionStatus.CLARIFY,
                                   reason=self._unknown_question(common["pointed"]),  # type: ignore[arg-type]
                                   **common)  # type: ignore[arg-type]
        if problems:
            return CommandSequence(tuple(subs), FusionStatus.CLARIFY, reason=problems[0][0],
                                   **common)  # type: ignore[arg-type]
        two = self._pointed_at_two(subs)
        if two:
            return CommandSequence(tuple(subs), FusionStatus.CLARIFY, reason=two,
                                   **common)  # type: ignore[arg-type]
        return CommandSequence(tuple(subs), FusionStatus.COMPLETE, **common)  # type: ignore[arg-type]

    def _pointed_at_two(self, subs: list[SubCommand]) -> str:
        """"Give me the cup, there@cup_red, there@cup_yellow": the arm was on two things of
        one kind while "this" / "there" / the noun was said, and the program uses one of
        them: which? (Not after a correction: "the cup@cup_left, no, the cup@cup_right".)"""
        if any("corrected" in n or "taken back" in n for n in self.reading.notes):
            return ""
        by_class: dict[str, list[str]] = {}
        for w in self._transcript:
            named = [self.vocab.classify(t) for t in split_tokens(w.text)]
            if not any(k is not None and (k[0] == "class" or k == ("control", "pronouns"))
                       for k in named):  # a noun, or "this" / "that" / "there"...
                continue
            rays = self._rays_during(w.t_start, w.t_end)
            if not rays:
                continue
            seen = resolve_deictic(rays, self.objects, max_distance_m=self.config.max_distance_m,
                                   min_separation=self.config.min_separation)
            obj = next((o for o in self.objects if o.id == seen.object_id), None)
            if obj is not None and obj.id not in by_class.setdefault(obj.cls, []):
                by_class[obj.cls].append(obj.id)
        ids_here = {o.id for o in self.objects}
        used = {sub.object_id for sub in subs if sub.object_id} | {
            v for sub in subs for _, v in sub.metrics if isinstance(v, str) and v in ids_here}
        for ids in by_class.values():  # (a push's "near" landmark is used too)
            if len(ids) > 1 and used & set(ids) and set(ids) - used:
                names = " or the ".join(self._name(i) for i in ids[:2])
                return f"you pointed at two: the {names}. Which one do you mean?"
        return ""

    def _place_once(self, resolved: list[tuple[SubCommand, str, tuple[Candidate, ...]]]
                    ) -> list[tuple[SubCommand, str, tuple[Candidate, ...]]]:
        """One step's sub-commands without a target step that repeats the one before it:
        "in the bowl - no, the yellow bowl, pour it there" names the place twice."""
        def key(sub: SubCommand) -> tuple[str, str | None, tuple[tuple[str, ParamValue], ...]]:
            return sub.action, sub.object_id, sub.metrics

        return [r for k, r in enumerate(resolved) if not (
            k and r[0].object_id is not None and not r[1]
            and key(r[0]) == key(resolved[k - 1][0])
            and self.vocab.actions[r[0].action].object_role == "target")]

    def _without_tool_picks(self, subs: list[SubCommand]) -> list[SubCommand]:
        """"take the towel and wipe the plate": the wipe fetches its towel itself, so a pick
        of the tool right before the step that uses it is no step of its own."""
        classes = {o.id: o.cls for o in self.objects}
        out: list[SubCommand] = []
        for k, sub in enumerate(subs):
            nxt = subs[k + 1] if k + 1 < len(subs) else None
            if sub.action == "pick" and nxt is not None and sub.object_id is not None and \
                    nxt.action in self.vocab.actions and \
                    classes.get(sub.object_id) in self.vocab.actions[nxt.action].tools and \
                    sub.object_id != self.holding:
                continue
            out.append(sub)
        return out

    def _unknown_question(self, pointed: tuple[PointedAt, ...]) -> str:
        words = self.reading.unknown
        quoted = " or ".join(f"'{w}'" for w in words[:2])
        question = f"I don't know {quoted}."
        if pointed:
            obj = next((o for o in self.objects if o.id == pointed[-1].object_id), None)
            if obj is not None:
                return f"{question} Do you mean the {obj.colour} {obj.cls} you are pointing at?"
        return f"{question} Please say it another way, or point and say 'this'."

    def _accounted(
        self, draft: _Draft, previous_grasp: str | None
    ) -> list[tuple[SubCommand, str, tuple[Candidate, ...]]]:
        """The draft resolved, with a question when something said in it is used by none of
        its steps ("take this to the small bowl ... then that into the big one": never drop
        the small bowl silently). Slots left out on purpose (the bin of a throw, "that"
        meaning the held object) are marked as dropped by _resolve_draft."""
        self._used, self._dropped = set(), set()
        self._place_filled = False
        out = self._resolve_draft(draft, previous_grasp)
        used = [s for s in draft.slots if id(s) in self._used]
        objects = {sub.object_id for sub, _, _ in out if sub.object_id}
        left = [s for s in draft.slots if (s.cls or s.colour or s.pronoun)
                and id(s) not in self._used and id(s) not in self._dropped
                and not any(self._restates(s, u, objects) for u in used)]
        unused_quantities = [q for q in draft.quantities
                             if not any(m in self._metric_names(draft, out)
                                        for m in self.lexicon.quantities.get(q, {}))]
        if draft.open_place and not draft.taken_back and out and not self._place_filled and \
                self.vocab.actions[out[-1][0].action].object_role == "target" and \
                not any(s.after_prep for s in draft.slots):
            draft = dataclasses.replace(draft, taken_back="where")
        if draft.taken_back and out:
            sub, _, cands = out[-1]
            out[-1] = (sub, _OPEN_QUESTIONS.get(draft.taken_back, "what did you mean?"), cands)
            return out
        takes = self._metric_names(draft, out)
        unused_measures = [m for m in draft.measure_words if m not in takes and m not in (
            "direction", "near", "speed")]
        if unused_measures:  # "16 cm further from me. Bin it.": a throw takes no distance
            unused_quantities = [*unused_quantities, "measure"]
            draft.quantity_words.setdefault("measure", draft.measure_words[unused_measures[0]])
        if (left or unused_quantities) and out and not any(problem for _, problem, _ in out):
            quantity = unused_quantities[0] if unused_quantities else ""
            what = (f"the {self._slot_words(left[0])}" if left
                    else f"'{draft.quantity_words.get(quantity, quantity)}'")
            sub, _, cands = out[-1]
            out[-1] = (sub, f"I heard {what} but not what to do with it: please say that "
                            f"step again", cands)
        return out

    def _metric_names(self, draft: _Draft,
                      out: list[tuple[SubCommand, str, tuple[Candidate, ...]]]) -> set[str]:
        """The metrics the draft's steps can take (where a size word can go)."""
        return {m for sub, _, _ in out for m in self.vocab.actions[sub.action].defaults}

    def _restates(self, slot: _Slot, used: _Slot, objects: set[str]) -> bool:
        """slot says again what a used slot says ("the box, the yellow box, bring it"; "the
        milk ... could I have the milk"): no word of one contradicts the other, and it picks
        an object a step uses (or, unresolved, nothing says it is another)."""
        pairs = ((slot.cls or slot.one_cls, used.cls or used.one_cls),
                 (slot.colour, used.colour), (slot.superlative, used.superlative),
                 (slot.order, used.order), (slot.relation, used.relation))
        if any(a is not None and b is not None and a != b for a, b in pairs):
            return False
        found = self._resolve_slot(slot, exclude=None).object_id
        return found in objects if found is not None else slot.pronoun is None

    @staticmethod
    def _slot_words(slot: _Slot) -> str:
        words = [w for w in (slot.colour, slot.cls or slot.one_cls) if w]
        return " ".join(words) or slot.pronoun or "one"

    def _resolve_draft(
        self, draft: _Draft, previous_grasp: str | None
    ) -> list[tuple[SubCommand, str, tuple[Candidate, ...]]]:
        action = self.vocab.actions[draft.action]
        slots = [s for s in draft.slots if s.said or s.relation]
        kept = [s for k, s in enumerate(slots) if not (
            k > 0 and self._bare_unpointed(s))]  # "the cup behind the bowl, pick that one up"
        kept_ids = {id(s) for s in kept}
        self._dropped.update(id(s) for s in slots if id(s) not in kept_ids)
        # ("second bowl from the left - pop the red cup in there": there is the bowl)
        there = any(s.after_prep and id(s) not in kept_ids for s in slots)
        slots = kept
        if (draft.place_back or there) and draft.pre is not None and len(slots) >= 2 and \
                slots[0] is draft.pre and action.object_role == "target":
            # "whatever's in front of the bowl, stick the red cup on it": the place said first
            slots = [*slots[1:], slots[0]]
            slots[-1].after_prep = True
        previous = self._previous
        if draft.open_place and len(slots) == 1 and not slots[0].after_prep and \
                self._last_place is not None and action.object_role == "target":
            # "pour some cereal in the bowl, ... then pour the milk in": in the same place
            slots = [slots[0], self._last_place]
            self._dropped.add(id(self._last_place))
            self._place_filled = True
        if draft.place_back and len(slots) == 1 and previous is not None \
                and action.object_role == "target":
            # "push the plate away and then put the bottle on it": on what the step before
            # moved; "put the red cup on it, then the blue one on it as well": the same place
            said_before = [s for s in previous.slots if s.said]
            placed = next((o for o in self.objects if o.id == self._previous_target), None)
            like = bool(said_before) and slots[0].cls in (None, said_before[0].cls)
            if previous.place_back and draft.again_of is previous and placed is not None and \
                    like:  # (not "..., and a bit of milk in it": in the cup just put there)
                slots = [slots[0], _Slot(cls=placed.cls, colour=placed.colour, after_prep=True)]
            elif said_before:
                slots = [slots[0], said_before[-1]]
                self._dropped.add(id(said_before[-1]))
        if not slots and draft.it and action.object_role in ("grasp", "contact", "area") and \
                previous is not None and not draft.after_connector:
            # "pick... that one, pick it up": "it" is what the step before named
            said_before = [s for s in previous.slots if s.said]
            if said_before:
                slots = said_before[-1:]
                self._dropped.add(id(said_before[-1]))
        if draft.pre is not None and len(slots) >= 2 and slots[0] is draft.pre:
            # "cereal first: tip some from the box into the bowl", "the yellow bowl, put the
            # red cup in the yellow bowl": the thing said first is said again in the step
            pre_obj = self._resolve_slot(draft.pre, exclude=None).object_id
            if pre_obj is not None and any(self._restates(s, draft.pre, {pre_obj})
                                           and s.pronoun is None for s in slots[1:]):
                self._dropped.add(id(slots[0]))
                slots = slots[1:]
        if draft.action == "put_down" and slots and slots[-1].after_prep and \
                "put" in self.vocab.actions:
            # "set it down in the yellow bowl": down somewhere is a put
            draft = dataclasses.replace(draft, action="put")
            action = self.vocab.actions["put"]
        if draft.said.lower().strip(",.!?").split()[:1] in (["fill"], ["fills"], ["top"]) and \
                len(slots) == 2 and not slots[1].after_prep:
            # "fill the bowl halfway with the milk", "top up the cup with milk": the milk
            # goes into the bowl
            slots = [slots[1], slots[0]]
            slots[1].after_prep = True
        tools = [s for s in slots if s.cls in action.tools and s.pronoun is None]
        if tools and len(slots) > len(tools):  # "clean the table with the towel"
            self._dropped.update(id(s) for s in tools)
        if draft.pre is not None and action.object_role in ("grasp", "area") and \
                len(slots) - sum(t is not draft.pre for t in tools) >= 2 and \
                slots[0] is draft.pre:  # (not "the plate, wipe it with the towel")
            # "now that you've got the towel, wipe the table": the action names its own object
            self._dropped.add(id(slots[0]))
            slots = slots[1:]
        out: list[tuple[SubCommand, str, tuple[Candidate, ...]]] = []
        metrics = dict(draft.metrics)
        if draft.again_of is not None and draft.again_of.action == draft.action:
            # "nudge the small bowl a little toward me, and the big one too": the same way
            # (not "... left a bit and then the blue cup towards me": a way of its own)
            inherited = dict(draft.again_of.metrics)
            own_way = "direction" in metrics and metrics["direction"] != inherited.get(
                "direction")
            metrics = {**({} if own_way else inherited), **metrics}
            if not draft.quantities and not own_way:
                draft = dataclasses.replace(draft, quantities=list(draft.again_of.quantities))
        unpointed = [s for s in slots if s.pronoun and not (
            s.cls or s.colour or s.relation or s.order or s.superlative) and s.t_start
                     is not None and s.t_end is not None
                     and not self._points_at_something(s.t_start, s.t_end)
                     and self._tap_for.get(id(s)) is None]
        if unpointed and unpointed[0] is slots[0] and action.needs_held and (
                action.object_role == "none" or len(slots) >= 2):
            # "pour that into the bowl", "throw that away", not pointing: what is held
            self._dropped.add(id(slots[0]))
            slots = slots[1:]
            draft = dataclasses.replace(draft, it=True)
        if draft.back and not slots and action.object_role == "target" and \
                self.vocab.actions.get("put_down") is not None:
            draft = dataclasses.replace(draft, action="put_down")  # "stick it back"
            action = self.vocab.actions["put_down"]
            metrics.pop("direction", None)
        if draft.again_of is not None and action.object_role == "target" and len(slots) == 1 \
                and not slots[0].after_prep:
            # "put the pink cup in the bowl, and the green one too": the same target
            source: _Draft | None = draft.again_of
            while source is not None:  # "... then the green, then the white": the first target
                before = [s for s in source.slots if s.said or s.relation]
                if len(before) >= 2 or (source.it and len(before) == 1 and before[0].after_prep
                                        and "angle_deg" not in action.defaults):
                    # ("take the red cup, put it on the plate, and the blue one too"; a pour
                    # keeps what it pours: "..., then the blue cup too" is a second target)
                    slots = [slots[0], before[-1]]
                    break
                source = source.again_of
        if draft.again_of is not None:  # "... and the blue one in the yellow one"
            before = [s for s in draft.again_of.slots if s.said or s.relation]
            held = next((o for o in self.objects if o.id == previous_grasp), None)
            if draft.again_of.it and before and before[0].after_prep and held is not None:
                # "take the right cup, put it in the small bowl, and then the left one in
                # the big bowl": "it" was the cup, so the one is a cup
                before = [_Slot(cls=held.cls), *before]
            for k, slot in enumerate(slots):
                if slot.cls is None and k < len(before) and before[k].cls is not None:
                    slot.one_cls = before[k].cls
        here = metrics.get("direction") == "toward_user" and draft.to_here and \
            _verb_said(draft) not in _SLIDING_VERBS
        if (action.object_role == "target" and "direction" in metrics and len(slots) == 1
                and "angle_deg" not in action.defaults):
            # "move the plate closer to me": a put with a direction and no target is a push;
            # "put the bottle back": back where it came from; "bung the bottle over here":
            # lifted and brought to the person
            other = (self.vocab.actions.get("put_down") if draft.back else
                     self.vocab.actions.get("pass") if here else
                     next((a for a in self.vocab.actions.values()
                           if a.object_role == "contact"), None))
            if other is not None:
                draft = dataclasses.replace(draft, action=other.name)
                action = other
                if draft.back or here:
                    metrics.pop("direction", None)
        if action.object_role == "target" and "direction" not in action.takes:
            metrics.pop("direction", None)  # "now then, back, put the cup on the plate"
        self._apply_quantities(draft, action, metrics)
        if draft.action == "pass" and len(slots) >= 2 and slots[-1].after_prep and \
                (slots[-1].cls or slots[-1].colour) and \
                self.vocab.actions.get("put") is not None:
            # "what I want is the red cup in the green bowl": a wish for a put
            draft = dataclasses.replace(draft, action="put")
            action = self.vocab.actions["put"]
        if action.object_role == "none" and action.needs_held:
            # "throw it in the bin": the bin is where a throw goes anyway
            self._dropped.update(id(s) for s in slots if s.cls == "bin")
            slots = [s for s in slots if s.cls != "bin"]
        elif action.object_role == "target" and slots and self._is_bin(slots[-1]):
            # "put the rubbish in the bin" is a throw, "pour it into the bin" an empty
            other = self.vocab.actions.get("flush" if "angle_deg" in action.defaults
                                           else "throw")
            if other is not None:
                draft = dataclasses.replace(draft, action=other.name)
                action = other
                self._dropped.add(id(slots[-1]))
                slots = slots[:-1]
        if action.object_role == "none" and not action.needs_held and slots:
            # "reset it on that plate": home takes no object, so the words mean something else
            res = self._resolve_slot(slots[0], exclude=None)
            named = self._name(res.object_id) if res.object_id else "something"
            out.append((self._sub(draft.action, slots[0], res, metrics, draft.words),
                        f"I heard '{draft.words[0]}', which takes no object, but you named "
                        f"or pointed at the {named}: what should I do with it?", res.candidates))
            return out
        if action.object_role == "none" and action.needs_held and slots:
            takes_target = "angle_deg" in action.defaults  # "empty it into the bowl": a pour
            pour = self.vocab.actions.get("pour")
            # (an "it" that stands for the object said first is no target: "red cup: empty
            # it in the bin")
            it_is_target = draft.it and not (draft.pre is not None and slots[0] is draft.pre)
            into = len(slots) == 1 and slots[0].after_prep  # "empty the lot into the bowl"
            if takes_target and pour is not None and (len(slots) >= 2 or it_is_target or into):
                draft = dataclasses.replace(draft, action=pour.name)
                action = pour
            elif (len(slots) >= 2 or draft.it or into) and slots[-1].after_prep and \
                    pour is not None and "put" in self.vocab.actions and \
                    draft.action not in ("pass", "put_down"):
                # "dump this cup into that bowl": a second object is a target, never dropped;
                # a container into a container is a pour, anything else a put
                first_obj = self._resolve_slot(slots[0], exclude=None).object_id \
                    if len(slots) >= 2 else None
                target_obj = self._resolve_slot(slots[-1], exclude=None).object_id
                moved = first_obj or previous_grasp or self.holding
                both = [o for o in self.objects if o.id in (moved, target_obj)]
                # ("chuck it in the yellow bowl": a throw puts the thing itself in)
                tossed = draft.action == "throw" and _verb_said(draft) in _TOSSING_VERBS
                poured = ("angle_deg" in metrics or (len(both) == 2 and not tossed
                          and all(o.is_container for o in both)) or any(
                    "angle_deg" in self.lexicon.quantities.get(q, {})
                    for q in draft.quantities))  # "dump all of it in the bowl": a pour
                kind = "pour" if poured else "put"
                if first_obj is not None and first_obj == target_obj:
                    self._dropped.update(id(s) for s in slots[1:])
                    slots = slots[:1]  # "get rid of the rubbish there": one object, twice
                else:
                    draft = dataclasses.replace(draft, action=kind)
                    action = self.vocab.actions[kind]
                    self._apply_quantities(draft, action, metrics)
            if action.object_role == "none" and action.needs_held and slots and not (
                    takes_target and action.name == "pour"):
                # "throw this cup away", "give me the red cup": pick it first
                first = slots.pop(0)
                res = self._resolve_slot(first, exclude=None, picked=True)
                self._used.add(id(first))
                if res.object_id is None or res.object_id != (previous_grasp or self.holding):
                    # ("pick that cup and pass it": the cup is in the gripper already)
                    out.append((self._sub("pick", first, res, {}, ["(implicit)"]),
                                res.problem, res.candidates))
                out.append((self._sub(draft.action, None, _Resolved(None, (), ""), metrics,
                                      draft.words), "", ()))
                return out
        if action.object_role == "target" and "angle_deg" not in action.defaults and slots \
                and "pour" in self.vocab.actions:
            # "the milk in the bowl", holding the bottle "into the cup": its contents go in
            moved = (self._resolve_slot(slots[0], exclude=None).object_id if len(slots) >= 2
                     else previous_grasp or self.holding)
            target = self._resolve_slot(slots[-1], exclude=moved).object_id
            if self._is(moved, "poured") and self._is(target, "container"):
                draft = dataclasses.replace(draft, action="pour")
                action = self.vocab.actions["pour"]
                self._apply_quantities(draft, action, metrics)
        if action.object_role == "target" and len(slots) >= 2 and action.needs_held and \
                all(s.after_prep for s in slots):
            # "pour a little into the red cup, a little into the blue cup": one step per target
            for slot in slots:
                res = self._resolve_slot(slot, exclude=previous_grasp)
                out.append((self._sub(draft.action, slot, res, metrics, draft.words),
                            res.problem, res.candidates))
            return out
        if action.object_role == "target" and len(slots) >= 2:
            # "pour THIS cup into THAT bowl": the first object is picked first
            first = slots.pop(0)
            res = self._resolve_slot(first, exclude=None)
            obj = next((o for o in self.objects if o.id == res.object_id), None)
            again = slots[0]
            again_res = self._resolve_slot(again, exclude=None) if obj is not None else res
            same = obj is not None and (again_res.object_id == obj.id or (
                again_res.object_id is None
                and obj.id in {c.object_id for c in again_res.candidates}))
            if obj is not None and again.pronoun is None and again.said and same and \
                    (again.cls or again.one_cls) in (None, obj.cls) and \
                    again.colour in (None, obj.colour):
                # "tip that (points at the bowl) into the green one": one target, twice
                self._dropped.add(id(slots[0]))
                slots[0] = first
            else:
                out.append((self._sub("pick", first, res, {}, ["(implicit)"]), res.problem,
                            res.candidates))
                previous_grasp = res.object_id
        main = slots[0] if slots else None
        if action.object_role == "contact" and len(slots) >= 2:
            ref = self._resolve_slot(slots[1], exclude=None)
            self._used.add(id(slots[1]))
            pushed = self._resolve_slot(slots[0], exclude=None).object_id
            if ref.object_id and ref.object_id == pushed and "direction" in metrics:
                pass  # "shift the box there@box away from me": the box again, not a place
            elif ref.object_id:
                metrics["near"] = ref.object_id
            elif ref.problem:
                out.append((self._sub(draft.action, slots[1], ref, metrics, draft.words),
                            ref.problem, ref.candidates))
                return out
        elif action.object_role == "contact" and draft.near and "direction" not in metrics:
            metrics["direction"] = "toward_user"
        if main is None:
            res = _Resolved(None, (), "")
            if action.needs_object:
                res = _Resolved(None, (), f"{draft.action} what? Point at it and say 'this'")
            out.append((self._sub(draft.action, None, res, metrics, draft.words), res.problem, ()))
            return out
        exclude = (previous_grasp or self.holding) if action.object_role == "target" else None
        res = self._resolve_slot(main, exclude=exclude, picked=action.object_role == "grasp")
        if action.object_role == "target" and res.object_id is None and \
                len(res.candidates) > 1 and main.cls is None and main.one_cls is None and \
                main.pronoun is None:
            # "pour it into the blue one" (a blue cup and a blue towel): only one can take it
            kinds = ("container",) if "angle_deg" in action.defaults else ("container",
                                                                            "surface")
            fits = [c for c in res.candidates if any(self._is(c.object_id, k) for k in kinds)]
            if len(fits) == 1:
                res = _Resolved(fits[0].object_id, tuple(fits), "")
        if action.object_role == "area" and res.problem and main.cls in (None, "table") and \
                main.colour is None and main.superlative is None and main.order is None:
            res = _Resolved(None, res.candidates, "")  # "clean here": the table itself
        tool = next((o for o in self.objects if o.id == res.object_id and o.cls in action.tools),
                    None)
        if action.object_role == "area" and tool is not None:
            # "wash the towel in the machine": it wipes with the towel, it cannot wipe the towel
            res = _Resolved(None, res.candidates, f"I {draft.action} with the {tool.cls}: what "
                                                  f"should I {draft.action}?")
        out.append((self._sub(draft.action, main, res, metrics, draft.words), res.problem,
                    res.candidates))
        return out

    def _sub(self, action: str, slot: _Slot | None, res: _Resolved,
             metrics: dict[str, ParamValue], words: Iterable[str]) -> SubCommand:
        if slot is not None:
            self._used.add(id(slot))
        return SubCommand(
            action=action,
            cls=slot.cls if slot else None,
            colour=slot.colour if slot else None,
            object_id=res.object_id,
            pronoun=slot.pronoun if slot else None,
            pronoun_t=slot.t_start if slot else None,
            metrics=tuple(sorted(metrics.items())),
            candidates=res.candidates,
            words=tuple(words),
        )

    def _pointed(self) -> tuple[PointedAt, ...]:
        """The object pointed at for each pronoun heard, among all objects."""
        out = []
        for token, t0, t1 in self._pronouns:
            if t0 in self._slot_choice:
                out.append(PointedAt(token, t0, self._slot_choice[t0]))
                continue
            result = resolve_deictic(self._rays_at(t0, t1), self.objects,
                                     max_distance_m=self.config.max_distance_m,
                                     min_separation=self.config.min_separation)
            if result.object_id is not None:
                out.append(PointedAt(token, t0, result.object_id))
        return tuple(out)

    def _conflict(self, rays: list[PointingRay], chosen: Candidate, what: str) -> str:
        """The words and the arm disagree: the arm is on another object, and the nearest
        object that fits the words is well off the ray (a misheard class, a wrong colour)."""
        seen = resolve_deictic(rays, self.objects, max_distance_m=self.config.max_distance_m,
                               min_separation=self.config.min_separation)
        if seen.object_id is None or seen.object_id == chosen.object_id:
            return ""
        pointed = seen.candidates[0]
        # (or the arm is clearly on the other one and the named one only lies near the ray
        # behind it: "the red cup@bottle" with the cup just behind the bottle)
        if chosen.distance_m > max(self.config.conflict_distance_m,
                                   3.0 * pointed.distance_m) or (
                chosen.distance_m > 0.02 and chosen.distance_m > 2.0 * pointed.distance_m):
            obj = next(o for o in self.objects if o.id == pointed.object_id)
            return (f"you pointed at the {obj.colour} {obj.cls} but said '{what}': "
                    f"which do you mean?")
        return ""

    def _rays_during(self, t_start: float, t_end: float) -> list[PointingRay]:
        """Rays while a word is said, no margin."""
        lo = bisect.bisect_left(self._ray_times, t_start)
        hi = bisect.bisect_right(self._ray_times, t_end)
        return self._rays[lo:hi]

    def _rays_at(self, t_start: float, t_end: float) -> list[PointingRay]:
        """Rays of the pointing gesture around a pronoun: the window at the word, grown to
        the steady hold around it (more frames average out more noise)."""
        cfg = self.config
        lo = bisect.bisect_left(self._ray_times, t_start - cfg.ray_window_before_s)
        hi = bisect.bisect_right(self._ray_times, t_end + cfg.ray_window_after_s)
        core = self._rays[lo:hi]
        if len(core) < 3:
            return core
        axis = np.median(np.array([r.direction for r in core]), axis=0)
        axis /= max(float(np.linalg.norm(axis)), 1e-9)
        cos_cone = math.cos(math.radians(cfg.hold_cone_deg))
        wlo = bisect.bisect_left(self._ray_times, t_start - cfg.ray_window_before_s
                                 - cfg.hold_extend_s)
        whi = bisect.bisect_right(self._ray_times, t_end + cfg.ray_window_after_s
                                  + cfg.hold_extend_s)
        return [r for r in self._rays[wlo:whi] if float(np.dot(r.direction, axis)) >= cos_cone]

    def _resolve_slot(self, slot: _Slot, exclude: str | None,
                      picked: bool = False) -> _Resolved:
        """The object the slot names; picked: it is what the step grasps, so a description
        with no noun ("the tallest thing") passes over furniture (vocabulary: fixed)."""
        if slot.cls is None and slot.one_cls is not None and slot.pronoun is None:
            inherited = dataclasses.replace(slot, cls=slot.one_cls, one_cls=None)
            found = self._resolve_slot(inherited, exclude, picked)
            if found.object_id is not None or found.candidates:
                return found
            # "put it on the plate, then the blue one": no blue plate, so the kind of thing
            # this command moved before
            kinds = {o.id: o.cls for o in self.objects}
            moved = [*reversed(self._chosen), *([self.holding] if self.holding else [])]
            for cls in dict.fromkeys(kinds.get(i) for i in moved):
                if cls is None or cls == slot.one_cls:
                    continue
                found = self._resolve_slot(dataclasses.replace(slot, cls=cls, one_cls=None),
                                           exclude, picked)
                if found.object_id is not None and not found.problem:
                    return found
        cands = [o for o in self.objects if o.id != exclude]
        if picked and slot.cls is None and slot.pronoun is None:
            cands = [o for o in cands if not self._is(o.id, "fixed")]
        what = " ".join(x for x in (slot.colour, slot.cls) if x) or "object"
        if slot.cls == "table":
            return _Resolved(None, (), "")
        if slot.cls is not None:
            cands = [o for o in cands if o.cls == slot.cls]
            if not cands:
                return _Resolved(None, (), f"I see no {slot.cls} on the table")
        if slot.colour is not None:
            cands = [o for o in cands if o.colour == slot.colour]
            if not cands:
                return _Resolved(None, (), f"I see no {what} on the table")
        if slot.superlative is not None and slot.order is not None and slot.pronoun is None:
            return self._by_corner(slot, cands, what)  # "the front cup on my right"
        described: str | None = None  # the one object a relation or superlative picks
        if slot.relation is not None and slot.landmark is not None:
            found = self._by_relation(slot, cands, what)
            if found.problem:
                return found
            described = found.object_id
        elif slot.superlative is not None and (len(cands) > 1 or slot.superlative == "other"):
            found = self._by_superlative(slot.superlative, cands, what)
            if found.problem and slot.pronoun is None:
                return found
            described = found.object_id
        elif slot.order is not None and slot.pronoun is not None and slot.cls is not None \
                and len(cands) > 1:
            # "the left cup, that one" while pointing: the arm and the words must agree
            described = self._by_order(slot, cands, what).object_id
        if described is not None:
            cands = [o for o in cands if o.id == described] if slot.pronoun is None else cands
        if slot.pronoun is None:
            if slot.order is not None and len(cands) > 1:
                return self._order_and_arm(slot, cands, what)
            rays = self._rays_at(*slot.noun_t) if slot.noun_t is not None else []
            if len(cands) == 1:
                only = Candidate(cands[0].id, 0.0)
                conflict = ""
                # the words name one object: only an arm on another *while* the noun is said
                # disagrees ("put the cup@cup_red in the bowl": the arm still on the cup as
                # "bowl" starts is the gesture before, not another bowl)
                during = self._rays_during(*slot.noun_t) if slot.noun_t is not None else []
                if during and described is None:
                    near = resolve_deictic(during, cands, max_distance_m=math.inf,
                                           min_separation=0.0)
                    if near.candidates:
                        conflict = self._conflict(during, near.candidates[0], what)
                if conflict:  # "the red cup" while pointing at the blue one
                    return _Resolved(None, (only,), conflict)
                return _Resolved(cands[0].id, (only,), "")
            if rays:  # "hand me the mug" while pointing at one
                result = resolve_deictic(rays, cands,
                                         max_distance_m=self.config.max_distance_m,
                                         min_separation=self.config.min_separation)
                if result.object_id is not None:
                    conflict = self._conflict(rays, result.candidates[0], what)
                    if conflict:
                        return _Resolved(None, result.candidates[:1], conflict)
                    return _Resolved(result.object_id, result.candidates, "")
            said_before = {o.id for o in cands if o.id == self.holding or o.id in self._chosen}
            if len(said_before) == 1 and slot.colour is None and slot.superlative is None \
                    and slot.order is None and slot.relation is None:
                # "pour a bit in the red cup, then give us the cup": the cup said before
                # (or the one in the gripper), not another one
                return _Resolved(said_before.pop(), (), "")
            pointed = self._pointed_when_said_before(slot, cands)
            if pointed is not None:
                # "the cup@cup_left, dear, the cup, can I have the cup": pointed at once
                return _Resolved(pointed, (Candidate(pointed, 0.0),), "")
            names = ", ".join(o.id for o in cands)
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in cands),
                             f"which {what}? I see {names}: point at it and say 'this'")
        tapped = self._tap_for.get(id(slot))
        if tapped is None and slot.pronoun in ("that", "those", "there") and (
                slot.cls or slot.colour) \
                and slot.t_start is not None and \
                slot.t_end is not None and not self._points_at_something(slot.t_start, slot.t_end):
            # "would you set that cup down": not pointing, "that" is only "the"
            return self._resolve_slot(dataclasses.replace(slot, pronoun=None, t_start=None,
                                                          t_end=None), exclude)
        if tapped is None and slot.pronoun == "this" and (slot.cls or slot.colour) and \
                self.holding is not None and any(o.id == self.holding for o in cands) and \
                slot.t_start is not None and slot.t_end is not None and \
                not self._points_at_something(slot.t_start, slot.t_end):
            # "empty this cup into the bin" while holding a cup, not pointing: the one held
            return _Resolved(self.holding, (Candidate(self.holding, 0.0),), "")
        if tapped is not None:
            if any(o.id == tapped for o in cands):
                return _Resolved(tapped, (Candidate(tapped, 0.0),), "")
            obj = next((o for o in self.objects if o.id == tapped), None)
            if obj is None:
                return _Resolved(None, (), f"you tapped {tapped}, which I no longer see")
            return _Resolved(None, (Candidate(tapped, 0.0),),
                             f"you tapped the {obj.cls} but said '{what}'")
        assert slot.t_start is not None and slot.t_end is not None
        rays = self._rays_at(slot.t_start, slot.t_end)
        result = resolve_deictic(rays, cands, max_distance_m=self.config.max_distance_m,
                                 min_separation=self.config.min_separation)
        problem = result.reason
        if result.object_id is not None and (slot.cls or slot.colour):
            conflict = self._conflict(rays, result.candidates[0], what)
            if conflict:
                return _Resolved(None, result.candidates[:1], conflict)
        if result.object_id is not None and described is not None \
                and result.object_id != described:
            said = self._name(described)
            return _Resolved(None, result.candidates[:1],
                             f"you pointed at the {self._name(result.object_id)} but described "
                             f"the {said}: which do you mean?")
        if result.object_id is not None:
            self._slot_choice[slot.t_start] = result.object_id
        if problem and result.rays_used == 0:
            problem = (f"I heard '{slot.pronoun}' but did not see you point: "
                       f"please point at the {what}")
        return _Resolved(result.object_id, result.candidates, problem)


    def _pointed_when_said_before(self, slot: _Slot, cands: list[SceneObject]) -> str | None:
        """The one candidate the arm pointed at while the same noun was said earlier in this
        command ("the cup@cup_left, ..., can I have the cup"), or None."""
        if slot.cls is None:
            return None
        seen = set()
        for other in [*(s for d in self._drafts for s in d.slots), self._pre_slot]:
            if other is None or other is slot or other.noun_t is None or \
                    other.cls != slot.cls or (slot.colour and other.colour != slot.colour):
                continue
            during = self._rays_during(*other.noun_t)
            if during:
                near = resolve_deictic(during, cands, max_distance_m=self.config.max_distance_m,
                                       min_separation=self.config.min_separation)
                if near.object_id is not None:
                    seen.add(near.object_id)
        return seen.pop() if len(seen) == 1 else None

    def _points_at_something(self, t_start: float, t_end: float) -> bool:
        """The arm points at an object around these times (a tracked arm at rest gives rays
        too, so rays alone do not mean pointing)."""
        rays = self._rays_at(t_start, t_end)
        if not rays:
            return False
        seen = resolve_deictic(rays, self.objects, max_distance_m=self.config.max_distance_m,
                               min_separation=self.config.min_separation)
        return seen.object_id is not None

    def _bare_unpointed(self, slot: _Slot) -> bool:
        """"that" / "that one" said without pointing and without a noun: it refers back."""
        return (slot.pronoun is not None and slot.cls is None and slot.colour is None
                and slot.order is None and slot.superlative is None and slot.relation is None
                and slot.t_start is not None and slot.t_end is not None
                and not self._points_at_something(slot.t_start, slot.t_end)
                and self._tap_for.get(id(slot)) is None)

    def _is_bin(self, slot: _Slot) -> bool:
        """The slot names the bin ("in the bin", "in the black one" when the bin is black)."""
        if slot.cls is not None:
            return slot.cls == "bin"
        if slot.pronoun is not None:
            return False
        found = self._resolve_slot(slot, exclude=None)
        obj = next((o for o in self.objects if o.id == found.object_id), None)
        return obj is not None and obj.cls == "bin"

    def _apply_quantities(self, draft: _Draft, action: ActionDefinition,
                          metrics: dict[str, ParamValue]) -> None:
        """"a little": 30 degrees for a pour, 5 cm for a push (the action decides)."""
        for name in draft.quantities:
            for metric, value in self.lexicon.quantities.get(name, {}).items():
                if metric in action.defaults:
                    if metric not in draft.measure_words:  # a number said is more precise
                        metrics[metric] = value  # ("nearly all of it, about 120 degrees")
                    break

    def _is(self, object_id: str | None, what: str) -> bool:
        """Whether the object's class is poured / a container (vocabulary.toml)."""
        obj = next((o for o in self.objects if o.id == object_id), None)
        info = self.vocab.classes.get(obj.cls) if obj is not None else None
        return bool(info is not None and getattr(info, what))

    def _order_and_arm(self, slot: _Slot, cands: list[SceneObject], what: str) -> _Resolved:
        """"put the left cup@cup_right on the plate": the place word picks one, and an arm on
        another of them while the noun is said makes it a question, not a guess."""
        found = self._by_order(slot, cands, what)
        during = self._rays_during(*slot.noun_t) if slot.noun_t is not None else []
        if found.object_id is None or not during:
            return found
        seen = resolve_deictic(during, cands, max_distance_m=self.config.max_distance_m,
                               min_separation=self.config.min_separation)
        if seen.object_id is None or seen.object_id == found.object_id:
            return found
        said = {"leftmost": "left", "rightmost": "right"}.get(slot.order or "", slot.order)
        return _Resolved(None, (Candidate(found.object_id, 0.0), seen.candidates[0]),
                         f"you pointed at the {self._name(seen.object_id)} but said "
                         f"'the {said} {what}': which do you mean?")

    def _name(self, object_id: str) -> str:
        """"white cup"; where another looks the same, also its side as the person sees it
        ("white cup on your left")."""
        obj = next((o for o in self.objects if o.id == object_id), None)
        if obj is None:
            return object_id
        alike = sorted((o for o in self.objects if (o.colour, o.cls) == (obj.colour, obj.cls)),
                       key=lambda o: o.position[1])
        if len(alike) < 2:
            return f"{obj.colour} {obj.cls}"
        side = ("on your left" if alike[0] is obj else "on your right" if alike[-1] is obj
                else "in the middle")
        return f"{obj.colour} {obj.cls} {side}"

    def _person_xy(self) -> tuple[float, float]:
        """Where the person is (the median elbow of the rays), else across the table."""
        if self._rays:
            origins = np.median(np.array([r.origin for r in self._rays]), axis=0)
            return float(origins[0]), float(origins[1])
        return PERSON_XY_DEFAULT

    def _landmark_marks(self, lm: _Slot, lm_what: str
                        ) -> tuple[list[SceneObject], _Resolved | None]:
        """The objects a landmark's words (and the arm, for "that one") fit."""
        marks = list(self.objects)
        if lm.cls is not None:
            marks = [o for o in marks if o.cls == lm.cls]
        if lm.colour is not None:
            marks = [o for o in marks if o.colour == lm.colour]
        if lm.pronoun is not None and lm.t_start is not None and lm.t_end is not None:
            seen = resolve_deictic(self._rays_at(lm.t_start, lm.t_end), marks,
                                   max_distance_m=self.config.max_distance_m,
                                   min_separation=self.config.min_separation)
            marks = [o for o in marks if o.id == seen.object_id] if seen.object_id else marks
        if not marks:
            return marks, _Resolved(None, (), f"I see no {lm_what} on the table")
        if len(marks) > 1 and (lm.superlative is not None or lm.order is not None) and (
                lm.cls is not None or lm.colour is not None):  # (not "by the right corner")
            # "the cup next to the big bowl": which bowl first
            which = (self._by_superlative(lm.superlative, marks, lm_what)
                     if lm.superlative is not None else self._by_order(lm, marks, lm_what))
            if which.object_id is None:
                return marks, which
            marks = [o for o in marks if o.id == which.object_id]
        return marks, None

    def _between(self, slot: _Slot, marks: list[SceneObject], cands: list[SceneObject],
                 what: str, lm_what: str) -> _Resolved:
        """"the bowl between the box and the cup", "the thing between the two cups": the
        object clearly nearest the middle of the two, and between them, else a question.
        A place with no noun ("pour it between the bowls") is asked about: a gap between
        two things is no container."""
        if slot.after_prep and slot.cls is None and slot.colour is None:
            return _Resolved(None, (), f"what between the {lm_what}s do you mean?")
        if slot.landmark2 is not None:
            lm2 = slot.landmark2
            lm2_what = " ".join(x for x in (lm2.colour, lm2.cls) if x) or "object"
            second, problem = self._landmark_marks(lm2, lm2_what)
            if problem is not None:
                return problem
            ends = [*marks[:1], *second[:1]] if len(marks) == 1 and len(second) == 1 else []
            if not ends:
                many = marks if len(marks) > 1 else second
                return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in many),
                                 f"which {lm_what if len(marks) > 1 else lm2_what} do you "
                                 f"mean? I see {len(many)}")
        elif len(marks) == 2:
            ends = marks  # "between the two cups"
        else:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in marks),
                             f"between which two? I see {len(marks)} of them")
        a, b = (np.array(o.position[:2]) for o in ends)
        span = b - a
        length2 = max(float(np.dot(span, span)), 1e-9)

        def along(o: SceneObject) -> float:
            return float(np.dot(np.array(o.position[:2]) - a, span)) / length2

        middle = (a + b) / 2
        pool = sorted((o for o in cands if o.id not in {e.id for e in ends}
                       and 0.1 < along(o) < 0.9),
                      key=lambda o: float(np.linalg.norm(np.array(o.position[:2]) - middle)))
        if not pool:
            return _Resolved(None, (), f"I see no {what} between them")
        gaps = [float(np.linalg.norm(np.array(o.position[:2]) - middle)) for o in pool[:2]]
        if len(pool) > 1 and gaps[1] - gaps[0] < NEAREST_MARGIN_M:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in pool[:2]),
                             f"which {what}? two are about as far between them")
        return _Resolved(pool[0].id, (Candidate(pool[0].id, 0.0),), "")

    def _by_relation(self, slot: _Slot, cands: list[SceneObject], what: str) -> _Resolved:
        """"the cup next to the bottle", "the bowl behind the plate": geometry on the scene,
        from the person's side (behind = farther from the person)."""
        assert slot.landmark is not None and slot.relation is not None
        lm = slot.landmark
        lm_what = " ".join(x for x in (lm.colour, lm.cls) if x) or "object"
        marks, problem = self._landmark_marks(lm, lm_what)
        if problem is not None:
            return problem
        if slot.relation == "between":
            return self._between(slot, marks, cands, what, lm_what)
        if len(marks) > 1 and slot.relation == "near" and slot.cls is not None and \
                len(cands) == 1 and cands[0] not in marks:
            # "the bottle next to my cup" with one bottle: which cup does not matter
            return _Resolved(cands[0].id, (Candidate(cands[0].id, 0.0),), "")
        if len(marks) > 1:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in marks),
                             f"which {lm_what} do you mean? I see {len(marks)}")
        mark = marks[0]
        mx, my = mark.position[0], mark.position[1]
        px, py = self._person_xy()
        toward = np.array([px - mx, py - my])
        toward /= max(float(np.linalg.norm(toward)), 1e-9)
        side = {"behind": -1.0, "front": 1.0}

        def fits(o: SceneObject) -> bool:
            d = np.array([o.position[0] - mx, o.position[1] - my])
            if slot.relation in side:
                return float(np.dot(d, toward)) * side[slot.relation] > RELATION_MARGIN_M
            if slot.relation == "left_of":
                return o.position[1] < my - RELATION_MARGIN_M
            if slot.relation == "right_of":
                return o.position[1] > my + RELATION_MARGIN_M
            return True

        axis = {"behind": -toward, "front": toward, "left_of": np.array([0.0, -1.0]),
                "right_of": np.array([0.0, 1.0])}.get(slot.relation)

        def cost(o: SceneObject) -> float:
            d = np.array([o.position[0] - mx, o.position[1] - my])
            if axis is None:
                return float(np.linalg.norm(d))
            along = float(np.dot(d, axis))
            return abs(float(d[0] * axis[1] - d[1] * axis[0])) + 0.5 * along  # in line first

        pool = sorted((o for o in cands if o.id != mark.id and fits(o)), key=cost)
        if not pool:
            return _Resolved(None, (), f"I see no {what} {slot.relation.replace('_', ' ')} "
                                       f"the {lm_what}")
        if len(pool) > 1:
            d0, d1 = cost(pool[0]), cost(pool[1])
            if d1 - d0 < NEAREST_MARGIN_M:
                return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in pool[:2]),
                                 f"which {what}? two are about as near the {lm_what}")
        return _Resolved(pool[0].id, (Candidate(pool[0].id, 0.0),), "")

    def _by_superlative(self, superlative: str, cands: list[SceneObject],
                        what: str) -> _Resolved:
        """"the one closest to me", "the bigger bowl": the clear extreme, else a question."""
        px, py = self._person_xy()
        keys: dict[str, Callable[[SceneObject], float]] = {
            "closest_user": lambda o: math.dist(o.position[:2], (px, py)),
            "farthest_user": lambda o: -math.dist(o.position[:2], (px, py)),
            "biggest": lambda o: -o.width_m,
            "smallest": lambda o: o.width_m,
            "tallest": lambda o: -o.height_m,
            "shortest": lambda o: o.height_m,
        }
        if superlative == "other":  # "the other bowl": not the one already chosen
            chosen = set(self._slot_choice.values()) | set(self._chosen)
            rest = [o for o in cands if o.id not in chosen]
            kind = [o for o in self.objects if rest and o.cls == rest[0].cls]
            if len(rest) == 1 and len(kind) > 1:  # (one cup: there is no other)
                return _Resolved(rest[0].id, (Candidate(rest[0].id, 0.0),), "")
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in cands),
                             f"which {what}? I am not sure which one is the other")
        key = keys.get(superlative)
        if key is None:
            return _Resolved(None, (), f"which {what}?")
        ranked = sorted(cands, key=key)
        margin = (SIZE_MARGIN_M if superlative in ("biggest", "smallest", "tallest", "shortest")
                  else NEAREST_MARGIN_M)
        if len(ranked) > 1 and key(ranked[1]) - key(ranked[0]) < margin:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ranked[:2]),
                             f"which {what}? two look about the same to me")
        return _Resolved(ranked[0].id, (Candidate(ranked[0].id, 0.0),), "")

    def _by_corner(self, slot: _Slot, cands: list[SceneObject], what: str) -> _Resolved:
        """"the front cup on my right", "at the back on the left": the object furthest
        towards that corner of the table as the person sees it (front = nearer the person,
        +x; their left = -y), when it is clearly furthest; else a question. Other pairs (an
        ordinal count and a superlative, "the second biggest") are asked about."""
        depth = {"closest_user": 1.0, "farthest_user": -1.0}.get(slot.superlative or "")
        side = {"leftmost": -1.0, "rightmost": 1.0}.get(slot.order or "")
        if len(cands) == 1:  # "the white cup, the one at the front on the right": the one
            return _Resolved(cands[0].id, (Candidate(cands[0].id, 0.0),), "")
        if depth is None and side is not None and slot.superlative is not None:
            # "the small bowl, on my right": the size and the side must pick the same one
            by_size = self._by_superlative(slot.superlative, cands, what).object_id
            by_side = self._by_order(slot, cands, what).object_id
            if by_size is not None and by_size == by_side:
                return _Resolved(by_size, (Candidate(by_size, 0.0),), "")
        if depth is None or side is None:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in cands),
                             f"which {what}? please point at it")
        ranked = sorted(cands, key=lambda o: -(depth * o.position[0] + side * o.position[1]))
        score = [depth * o.position[0] + side * o.position[1] for o in ranked[:2]]
        if score[0] - score[1] < NEAREST_MARGIN_M:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ranked[:2]),
                             f"which {what}? two are about as far into that corner")
        return _Resolved(ranked[0].id, (Candidate(ranked[0].id, 0.0),), "")

    @staticmethod
    def _by_order(slot: _Slot, cands: list[SceneObject], what: str) -> _Resolved:
        """One of several alike objects by its place from the user's left (-y) or right."""
        ordered = sorted(cands, key=lambda o: o.position[1], reverse=slot.from_right)
        n = len(ordered)
        index = _ORDINALS.get(slot.order or "")
        if index is None:  # "middle"
            if n % 2 == 0:
                # no middle one in the row: the one clearly nearest the group's centre (the
                # cup the others stand around), else a question
                cx = sum(o.position[0] for o in ordered) / n
                cy = sum(o.position[1] for o in ordered) / n
                by_centre = sorted(ordered, key=lambda o: math.dist(o.position[:2], (cx, cy)))
                gap = (math.dist(by_centre[1].position[:2], (cx, cy))
                       - math.dist(by_centre[0].position[:2], (cx, cy))) if n > 1 else 0.0
                if n > 2 and gap >= NEAREST_MARGIN_M:
                    return _Resolved(by_centre[0].id, (Candidate(by_centre[0].id, 0.0),), "")
                return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ordered),
                                 f"which {what}? there is no middle one of {n}")
            index = n // 2
        if index >= n:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ordered),
                             f"there is no {slot.order} {what}: I see only {n}")
        chosen = ordered[index].id
        y = [o.position[1] for o in ordered]
        gaps = [abs(y[index] - y[k]) for k in (index - 1, index + 1) if 0 <= k < n]
        if gaps and min(gaps) < ORDER_MARGIN_M:  # two side by side, seen from the person
            side = "right" if slot.from_right else "left"
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ordered),
                             f"which {what}? two are about as far {side}")
        return _Resolved(chosen, (Candidate(chosen, 0.0),), "")


def raised_arm(skeleton: Skeleton) -> str:
    """"left" or "right": the arm whose wrist is higher (the right one when only it, or
    neither, is seen)."""
    left, right = skeleton.joints.get("left_wrist"), skeleton.joints.get("right_wrist")
    if left is None or not math.isfinite(left[2]):
        return "right"
    if right is None or not math.isfinite(right[2]):
        return "left"
    return "left" if left[2] > right[2] else "right"


def forearm_ray(skeleton: Skeleton, arm: str = "right") -> PointingRay | None:
    elbow = skeleton.joints.get(f"{arm}_elbow")
    wrist = skeleton.joints.get(f"{arm}_wrist")
    if elbow is None or wrist is None:
        return None
    return PointingRay.from_forearm(skeleton.t, elbow, wrist, arm=arm)


def close_after_speech(fuser: CommandFuser, tick_s: float) -> float | None:
    """Poll the fuser on a tick after its last word, as a live runtime does, until a pause
    closes the command; the time it closed, or None when no pause does (the command is not
    complete, or it was closed already by a word)."""
    if tick_s <= 0:
        raise ValueError(f"tick_s must be > 0, got {tick_s}")
    last = fuser.last_word_t
    if last is None or fuser.closed:
        return None
    # ticks on a grid after the last word; a little past the long pause is enough
    for k in range(1, math.ceil(fuser.config.pause_s / tick_s) + 2):
        t = last + k * tick_s
        if fuser.poll(t) is not None:
            return t
    return None


def fuse(
    words: Iterable[Word],
    rays: Iterable[PointingRay],
    objects: Sequence[SceneObject],
    vocabulary: Vocabulary | None = None,
    config: FusionConfig | None = None,
    skeletons: Iterable[Skeleton] = (),
    taps: Iterable[tuple[float, str]] = (),
    holding: str | None = None,
) -> CommandSequence:
    """Batch fusion over a whole recorded session, in time order."""
    fuser = CommandFuser(objects, vocabulary, config, holding=holding)
    for t, object_id in taps:
        fuser.add_selection(object_id, t)
    for ray in rays:
        fuser.add_ray(ray)
    for skeleton in skeletons:
        fuser.add_skeleton(skeleton)
    for word in sorted(words, key=lambda w: w.t_start):
        fuser.poll(word.t_start)  # a long pause may close the sequence before this word
        fuser.add_word(word)  # after closing, kept in the transcript but ignored
    return fuser.finish()
