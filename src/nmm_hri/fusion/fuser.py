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
from collections.abc import Iterable, Sequence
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
from nmm_hri.vocabulary import (
    Vocabulary,
    default_vocabulary,
    is_number_word,
    parse_number,
    split_tokens,
)

_UNIT_METRIC = {"degrees": "angle_deg", "centimetres": "distance_m", "seconds": "hold_s",
                "passes": "passes"}
_DIRECTION_GROUPS = ("left", "right", "away", "toward_user")
# how often a driver should poll(now) while listening: a pause's end is found this much late
# at worst, and a poll that does not close costs microseconds
POLL_TICK_S = 0.02
_CONNECTORS = frozenset(("and", "then", "also", "after", "afterwards", "next"))
# words that pick one of several alike objects by its place from the user's left (-y):
# "the leftmost cup", "the second cup from the right", "the middle bowl"
_ORDINALS = {"first": 0, "second": 1, "third": 2, "fourth": 3, "fifth": 4, "sixth": 5,
             "leftmost": 0, "rightmost": 0, "middle": None}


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
    arm: str = "right"  # which forearm points


@dataclass
class _Slot:
    pronoun: str | None = None
    t_start: float | None = None
    t_end: float | None = None
    cls: str | None = None
    colour: str | None = None
    order: str | None = None  # an ordinal word, counted from the left unless from_right
    from_right: bool = False


@dataclass
class _Draft:
    action: str
    slots: list[_Slot] = field(default_factory=list)
    metrics: dict[str, ParamValue] = field(default_factory=dict)
    words: list[str] = field(default_factory=list)
    near: bool = False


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
    ) -> None:
        self.objects = tuple(objects)
        self.vocab = vocabulary or default_vocabulary()
        self.config = config or FusionConfig()
        self._rays: list[PointingRay] = []
        self._taps: list[tuple[float, str]] = []  # (t, object id) chosen on a screen
        self._tap_for: dict[int, str] = {}  # id(slot) -> tapped object, set when closing
        self._pronouns: list[tuple[str, float, float]] = []  # every pronoun heard
        self._slot_choice: dict[float, str] = {}  # pronoun start -> object a slot chose
        self._ray_times: list[float] = []
        self._transcript: list[Word] = []
        self._ignored: list[str] = []
        self._drafts: list[_Draft] = []
        self._pre_slot: _Slot | None = None  # a deictic spoken before any action
        self._number: list[tuple[str, float]] = []
        self._closed: CommandSequence | None = None
        self._last_word_t: float | None = None
        self._last_token: str | None = None

    # ------------------------------------------------------------------ input
    def add_ray(self, ray: PointingRay) -> None:
        if ray.arm != self.config.arm:
            return
        i = bisect.bisect_right(self._ray_times, ray.t)
        self._ray_times.insert(i, ray.t)
        self._rays.insert(i, ray)

    def add_selection(self, object_id: str, t: float) -> None:
        """A deictic selection made another way (tapping the object on the camera view).

        Taps are matched to pronouns in order: the first tap is "this", the next "that"."""
        self._taps.append((t, object_id))
        self._taps.sort()

    def add_skeleton(self, skeleton: Skeleton) -> None:
        """Derive the forearm ray (elbow -> wrist) of the configured arm, if both are seen."""
        ray = forearm_ray(skeleton, self.config.arm)
        if ray is not None:
            self.add_ray(ray)

    def add_word(self, word: Word) -> None:
        self._transcript.append(word)
        if self._closed is not None:
            self._ignored.append(word.text)
            return
        self._last_word_t = word.t_end
        for token in split_tokens(word.text):
            self._last_token = token
            self._token(token, word)
            if self._closed is not None:
                return

    def poll(self, now: float) -> CommandSequence | None:
        """The closed sequence, if "finish", "cancel" or a pause after a complete intention
        (pause_needed() long)."""
        if self._closed is not None:
            return self._closed
        if (self._last_word_t is not None and self._drafts
                and now - self._last_word_t >= self.pause_needed()):
            self._flush_number(None)  # the pause ends a number too ("... ninety")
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
        """More is likely: a connector last, a number without its unit yet, or a last step
        with an open optional slot (a pick usually continues, a pour may get its angle, a
        push its direction)."""
        if not self._drafts or self._number or self._last_token in _CONNECTORS:
            return True
        draft = self._drafts[-1]
        action = self.vocab.actions[draft.action]
        role = action.object_role
        if role == "grasp":
            return True
        if role == "contact":
            return not (draft.near or "direction" in draft.metrics or len(draft.slots) >= 2)
        if role == "target" and not draft.slots:
            return True
        # the action's main metric (a pour's angle, a wipe's passes) not said yet
        main = next((m for m in _UNIT_METRIC.values() if m in action.defaults), None)
        return main is not None and main not in draft.metrics

    def finish(self) -> CommandSequence:
        """End of input: close whatever was said."""
        if self._closed is None:
            self._flush_number(None)
            self._closed = self._build("end")
        # words heard after closing are kept in the record, marked ignored
        return dataclasses.replace(self._closed, transcript=tuple(self._transcript),
                                   ignored_words=tuple(self._ignored))

    # ------------------------------------------------------------------ tokens
    def _token(self, token: str, word: Word) -> None:
        if token in _ORDINALS and not (token == "second" and self._number):  # not "2 second"
            slot = self._slot_for("order")
            slot.order, slot.from_right = token, token == "rightmost"
            self._note(token)
            return
        if is_number_word(token) and not (token in ("a", "and") and not self._number):
            self._number.append((token, word.t_start))
            return
        self._flush_number(token)
        kind = self.vocab.classify(token)
        if token in self.vocab.control.get("pronouns", ()):
            self._pronoun(token, word)
        elif kind is None:
            self._ignored.append(token)
        elif kind[0] == "control":
            self._control(kind[1], token, word)
        elif kind[0] == "action":
            self._drafts.append(_Draft(action=kind[1], words=[token]))
            if self._pre_slot is not None:
                self._drafts[-1].slots.append(self._pre_slot)
                self._pre_slot = None
        elif kind[0] == "class":
            slot = self._slot_for("cls")
            slot.cls = kind[1]
            self._note(token)
        elif kind[0] == "colour":
            slot = self._slot_for("colour")
            slot.colour = kind[1]
            self._note(token)

    def _note(self, token: str) -> None:
        if self._drafts:
            self._drafts[-1].words.append(token)

    def _current_slots(self) -> list[_Slot]:
        if self._drafts:
            return self._drafts[-1].slots
        if self._pre_slot is None:
            self._pre_slot = _Slot()
        return [self._pre_slot]

    def _slot_for(self, what: str) -> _Slot:
        slots = self._current_slots()
        if slots:
            last = slots[-1]
            if what == "cls" and last.cls is None:
                return last
            if what == "colour" and last.colour is None and last.cls is None:
                return last
            if what == "order" and last.order is None and last.cls is None:
                return last
            if what == "pronoun" and last.pronoun is None:
                return last
        if not self._drafts:  # only one slot before an action
            assert self._pre_slot is not None
            return self._pre_slot
        slot = _Slot()
        slots.append(slot)
        return slot

    def _pronoun(self, token: str, word: Word) -> None:
        slot = self._slot_for("pronoun")
        slot.pronoun, slot.t_start, slot.t_end = token, word.t_start, word.t_end
        self._pronouns.append((token, word.t_start, word.t_end))
        self._note(token)

    def _control(self, group: str, token: str, word: Word) -> None:
        if group in ("finish", "cancel", "stop"):
            self._note(token)
            if group == "finish":
                self._closed = self._build("finish")
            else:
                self._closed = CommandSequence(
                    subcommands=(), status=FusionStatus.CANCELLED,
                    reason="you said stop" if group == "stop" else "you cancelled the command",
                    closed_by=group, transcript=tuple(self._transcript),
                    ignored_words=tuple(self._ignored),
                )
            return
        if not self._drafts:
            self._ignored.append(token)
            return
        draft = self._drafts[-1]
        draft.words.append(token)
        last = draft.slots[-1] if draft.slots else None
        if group in ("left", "right") and last is not None and last.order in (
                "first", "second", "third", "fourth", "fifth", "sixth"):
            last.from_right = group == "right"  # "... from the right": the count's side
            return
        if group in ("slow", "fast"):
            draft.metrics["speed"] = group
        elif group == "near":
            draft.near = True
        elif group in _DIRECTION_GROUPS:
            draft.metrics["direction"] = group

    def _flush_number(self, next_token: str | None) -> None:
        """A finished run of number tokens: attach it to the unit that follows, or guess."""
        if not self._number:
            return
        tokens = [t for t, _ in self._number]
        self._number = []
        value = parse_number(tokens)
        if value is None or not self._drafts:
            self._ignored.extend(tokens)
            return
        draft = self._drafts[-1]
        unit_group = None
        if next_token is not None:
            kind = self.vocab.classify(next_token)
            if kind is not None and kind[0] == "control" and kind[1] in _UNIT_METRIC:
                unit_group = kind[1]
        if unit_group is None:  # a bare number: the action's main metric
            defaults = self.vocab.actions[draft.action].defaults
            unit_group = next(
                (g for g, m in _UNIT_METRIC.items() if m in defaults), None
            )
        if unit_group is None:
            self._ignored.extend(tokens)
            return
        metric = _UNIT_METRIC[unit_group]
        draft.metrics[metric] = value / 100.0 if metric == "distance_m" else value
        if metric == "passes":
            draft.metrics[metric] = int(value)
        draft.words.extend(tokens)

    # ------------------------------------------------------------------ closing
    def _build(self, closed_by: str) -> CommandSequence:
        pronoun_slots = sorted(
            (s for d in self._drafts for s in d.slots if s.pronoun is not None),
            key=lambda s: s.t_start or 0.0)
        self._tap_for = {id(s): obj for s, (_, obj) in zip(pronoun_slots, self._taps,
                                                           strict=False)}
        subs: list[SubCommand] = []
        problems: list[tuple[str, tuple[Candidate, ...]]] = []
        previous_grasp: str | None = None
        for draft in self._drafts:
            for sub, problem, cands in self._resolve_draft(draft, previous_grasp):
                subs.append(sub)
                if problem:
                    problems.append((problem, cands))
                if sub.action == "pick" and sub.object_id:
                    previous_grasp = sub.object_id
        common = dict(closed_by=closed_by, transcript=tuple(self._transcript),
                      ignored_words=tuple(self._ignored), pointed=self._pointed())
        if not subs:
            heard = " ".join(w.text for w in self._transcript) or "nothing"
            return CommandSequence((), FusionStatus.CLARIFY,
                                   reason=f"I did not hear an action I know in: {heard!r}",
                                   **common)  # type: ignore[arg-type]
        if problems:
            return CommandSequence(tuple(subs), FusionStatus.CLARIFY, reason=problems[0][0],
                                   **common)  # type: ignore[arg-type]
        return CommandSequence(tuple(subs), FusionStatus.COMPLETE, **common)  # type: ignore[arg-type]

    def _resolve_draft(
        self, draft: _Draft, previous_grasp: str | None
    ) -> list[tuple[SubCommand, str, tuple[Candidate, ...]]]:
        action = self.vocab.actions[draft.action]
        slots = list(draft.slots)
        out: list[tuple[SubCommand, str, tuple[Candidate, ...]]] = []
        metrics = dict(draft.metrics)
        if action.object_role == "target" and len(slots) >= 2:
            # "pour THIS cup into THAT bowl": the first object is picked first
            first = slots.pop(0)
            res = self._resolve_slot(first, exclude=None)
            out.append((self._sub("pick", first, res, {}, ["(implicit)"]), res.problem,
                        res.candidates))
            previous_grasp = res.object_id
        main = slots[0] if slots else None
        if action.object_role == "contact" and len(slots) >= 2:
            ref = self._resolve_slot(slots[1], exclude=None)
            if ref.object_id:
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
        exclude = previous_grasp if action.object_role == "target" else None
        res = self._resolve_slot(main, exclude=exclude)
        if action.object_role == "area" and res.problem and main.cls in (None, "table"):
            res = _Resolved(None, res.candidates, "")  # "clean here": the table itself
        out.append((self._sub(draft.action, main, res, metrics, draft.words), res.problem,
                    res.candidates))
        return out

    def _sub(self, action: str, slot: _Slot | None, res: _Resolved,
             metrics: dict[str, ParamValue], words: Iterable[str]) -> SubCommand:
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
        if chosen.distance_m > max(self.config.conflict_distance_m,
                                   3.0 * pointed.distance_m):
            obj = next(o for o in self.objects if o.id == pointed.object_id)
            return (f"you pointed at the {obj.colour} {obj.cls} but said '{what}': "
                    f"which do you mean?")
        return ""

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

    def _resolve_slot(self, slot: _Slot, exclude: str | None) -> _Resolved:
        cands = [o for o in self.objects if o.id != exclude]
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
        if slot.pronoun is None:
            if slot.order is not None and len(cands) > 1:
                return self._by_order(slot, cands, what)
            if len(cands) == 1:
                return _Resolved(cands[0].id, (Candidate(cands[0].id, 0.0),), "")
            names = ", ".join(o.id for o in cands)
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in cands),
                             f"which {what}? I see {names}: point at it and say 'this'")
        tapped = self._tap_for.get(id(slot))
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
        if result.object_id is not None:
            self._slot_choice[slot.t_start] = result.object_id
        if problem and result.rays_used == 0:
            problem = (f"I heard '{slot.pronoun}' but did not see you point: "
                       f"please point at the {what}")
        return _Resolved(result.object_id, result.candidates, problem)


    @staticmethod
    def _by_order(slot: _Slot, cands: list[SceneObject], what: str) -> _Resolved:
        """One of several alike objects by its place from the user's left (-y) or right."""
        ordered = sorted(cands, key=lambda o: o.position[1], reverse=slot.from_right)
        n = len(ordered)
        index = _ORDINALS.get(slot.order or "")
        if index is None:  # "middle"
            if n % 2 == 0:
                return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ordered),
                                 f"which {what}? there is no middle one of {n}")
            index = n // 2
        if index >= n:
            return _Resolved(None, tuple(Candidate(o.id, 0.0) for o in ordered),
                             f"there is no {slot.order} {what}: I see only {n}")
        chosen = ordered[index].id
        return _Resolved(chosen, (Candidate(chosen, 0.0),), "")


def forearm_ray(skeleton: Skeleton, arm: str = "right") -> PointingRay | None:
    elbow = skeleton.joints.get(f"{arm}_elbow")
    wrist = skeleton.joints.get(f"{arm}_wrist")
    if elbow is None or wrist is None:
        return None
    if not all(math.isfinite(v) for v in (*elbow, *wrist)):
        return None  # joints lifted from invalid depth
    direction = tuple(w - e for w, e in zip(wrist, elbow, strict=True))
    if sum(d * d for d in direction) < 1e-6:
        return None
    return PointingRay(t=skeleton.t, origin=elbow, direction=direction, arm=arm)  # type: ignore[arg-type]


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
) -> CommandSequence:
    """Batch fusion over a whole recorded session, in time order."""
    fuser = CommandFuser(objects, vocabulary, config)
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
