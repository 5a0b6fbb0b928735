"""A command grammar, and the grammatical sentence nearest to what the recogniser heard.

A grammar is a list of expressions per intent, each a sequence of elements: literal words,
a choice ``[a, b]``, an optional choice ``(a, b)`` or a slot ``$type:name`` whose values
are listed apart (the Rhino context layout of the speech-to-intent benchmark). It is the
model of what a command *can* be: :meth:`CommandGrammar.nearest` aligns a transcript with
every expression (a word edit distance where a substitution costs how different the two
words sound) and returns the closest sentences with their slots and cost. "Can I get a
light rose coffee" is one cheap substitution away from "... light roast coffee"; German
speech or a request the grammar has no sentence for is many edits away from all of them.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import NmmHriError
from nmm_hri.speech.repair import sound_distance

# a heard word no grammar word explains: a filler costs less to drop than a content word
FILLER_DROP_COST = 0.5
DROP_COST = 1.0
MISSING_COST = 1.0
_FILLERS = frozenset("um uh er erm ah oh please hi hey so okay ok like just and the".split())
_ONES = ("zero one two three four five six seven eight nine ten eleven twelve thirteen "
         "fourteen fifteen sixteen seventeen eighteen nineteen").split()
_TENS = "_ _ twenty thirty forty fifty sixty seventy eighty ninety".split()
_SPELLINGS = {"oz": "ounce", "ounces": "ounce", "expresso": "espresso", "&": "and"}


class GrammarError(NmmHriError):
    """A grammar file that does not follow the expected layout."""


def _number_words(n: int) -> list[str]:
    if n < 20:
        return [_ONES[n]]
    if n < 100:
        return [_TENS[n // 10]] + ([_ONES[n % 10]] if n % 10 else [])
    return list(str(n))


def normalise(text: str) -> tuple[str, ...]:
    """Lower-case words without punctuation; digits as words ("12-oz." -> twelve ounce)."""
    text = text.lower().replace("-", " ")
    text = re.sub(r"(\d+)\s*oz\b", r"\1 ounce", text)
    words: list[str] = []
    for raw in re.findall(r"[a-z0-9']+|&", text):
        raw = raw.strip("'")
        if not raw:
            continue
        if raw.isdigit():
            words.extend(_number_words(int(raw)))
        else:
            words.append(_SPELLINGS.get(raw, raw))
    return tuple(words)


@cache
def word_cost(heard: str, meant: str) -> float:
    """What substituting the grammar word ``meant`` for ``heard`` costs: 0 .. 1."""
    if heard == meant:
        return 0.0
    return min(1.0, sound_distance(heard, meant))


@dataclass(frozen=True)
class Element:
    """One position of an expression: the word sequences that may stand there."""

    choices: tuple[tuple[str, ...], ...]
    slot: str | None = None  # the slot this position fills (its value is the choice)
    optional: bool = False

    @cached_property
    def alternatives(self) -> tuple[tuple[str, ...], ...]:
        return (*self.choices, ()) if self.optional else self.choices


@dataclass(frozen=True)
class Expression:
    intent: str
    elements: tuple[Element, ...]


@dataclass(frozen=True)
class Parse:
    """A grammatical sentence: its intent, slot values, words, and how far it is from what
    was heard (0 = heard exactly; 1 = one word wrong)."""

    intent: str
    slots: Mapping[str, str]
    words: tuple[str, ...]
    cost: float
    heard: tuple[str, ...] = field(default=(), compare=False)
    # what aligning each slot's value with the words heard for it cost (0: heard as is)
    slot_costs: Mapping[str, float] = field(default_factory=dict, compare=False)

    @property
    def text(self) -> str:
        return " ".join(self.words)

    def key(self) -> tuple[str, tuple[tuple[str, str], ...]]:
        """What the command means (two sentences that differ only in filler words agree)."""
        return self.intent, tuple(sorted(self.slots.items()))


_ELEMENT = re.compile(r"\[([^\]]*)\]|\(([^)]*)\)|\$(\w+):(\w+)|([^\s\[\]()$]+)")


class CommandGrammar:
    """Expressions per intent and the values of each slot type."""

    def __init__(self, expressions: Sequence[Expression]) -> None:
        if not expressions:
            raise GrammarError("a grammar needs at least one expression")
        self.expressions = tuple(expressions)

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> CommandGrammar:
        """From the Rhino context layout: {context: {expressions: {intent: [..]},
        slots: {type: [values]}}}."""
        ctx = data.get("context", data)
        if not isinstance(ctx, Mapping) or not isinstance(ctx.get("expressions"), Mapping):
            raise GrammarError("expected a mapping 'context' with 'expressions' "
                               "(intent -> list of expressions) and 'slots'")
        slot_values = ctx.get("slots") or {}
        if not isinstance(slot_values, Mapping):
            raise GrammarError("'slots' should map each slot type to a list of values")
        values = {t: tuple(normalise(str(v)) for v in vs) for t, vs in slot_values.items()}
        out: list[Expression] = []
        for intent, lines in ctx["expressions"].items():
            if not isinstance(lines, list):
                raise GrammarError(f"intent {intent!r}: expected a list of expressions")
            for line in lines:
                out.append(Expression(str(intent), cls._elements(str(line), values)))
        return cls(out)

    @classmethod
    def from_yaml(cls, path: str | Path) -> CommandGrammar:
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise GrammarError(f"cannot read the grammar {path}: {exc}") from exc
        if not isinstance(data, Mapping):
            raise GrammarError(f"{path}: expected a YAML mapping with a 'context' key")
        return cls.from_mapping(data)

    @staticmethod
    def _elements(line: str, values: Mapping[str, tuple[tuple[str, ...], ...]]
                  ) -> tuple[Element, ...]:
        elements: list[Element] = []
        for choice, optional, slot_type, slot_name, word in _ELEMENT.findall(line):
            if slot_type:
                if slot_type not in values:
                    raise GrammarError(f"{line!r}: slot type ${slot_type} has no values "
                                       f"(known: {', '.join(sorted(values))})")
                elements.append(Element(values[slot_type], slot=slot_name))
            elif choice or optional:
                alts = tuple(normalise(a) for a in (choice or optional).split(","))
                elements.append(Element(tuple(a for a in alts if a), optional=bool(optional)))
            else:
                elements.append(Element((normalise(word),)))
        return tuple(e for e in elements if e.choices)

    # ------------------------------------------------------------------ what it contains
    @cached_property
    def words(self) -> frozenset[str]:
        return frozenset(w for e in self._distinct_elements for alt in e.choices for w in alt)

    @cached_property
    def _distinct_elements(self) -> tuple[Element, ...]:
        return tuple(dict.fromkeys(e for x in self.expressions for e in x.elements))

    @cached_property
    def slot_values(self) -> dict[str, frozenset[str]]:
        out: dict[str, set[str]] = {}
        for x in self.expressions:
            for e in x.elements:
                if e.slot:
                    out.setdefault(e.slot, set()).update(" ".join(c) for c in e.choices)
        return {k: frozenset(v) for k, v in out.items()}

    # ------------------------------------------------------------------ alignment
    def nearest(self, heard: str | Iterable[str], n: int = 3) -> list[Parse]:
        """The ``n`` closest grammatical readings (distinct meanings), cheapest first."""
        words = normalise(heard) if isinstance(heard, str) else tuple(heard)
        spans = {e: _ElementSpans(e, words) for e in self._distinct_elements}
        best: dict[tuple[str, tuple[tuple[str, str], ...]], Parse] = {}
        for x in self.expressions:
            parse = self._align(x, words, spans)
            k = parse.key()
            if k not in best or parse.cost < best[k].cost:
                best[k] = parse
        return sorted(best.values(), key=lambda p: p.cost)[:n]

    def parse(self, heard: str | Iterable[str]) -> Parse | None:
        """The reading when what was heard is exactly a sentence of the grammar."""
        top = self.nearest(heard, 1)
        return top[0] if top and top[0].cost == 0 else None

    @staticmethod
    def _align(x: Expression, words: tuple[str, ...],
               spans: Mapping[Element, _ElementSpans]) -> Parse:
        n = len(words)
        # cost[j]: the cheapest alignment of the elements so far with words[:j]
        cost = np.full(n + 1, np.inf)
        cost[0] = 0.0
        back: list[npt.NDArray[np.intp]] = []
        for e in x.elements:
            table = spans[e].cost  # (n+1, n+1): element over words[i:j]
            total = cost[:, None] + table
            back.append(total.argmin(axis=0))
            cost = total.min(axis=0)
        # trace back which words each element took and which choice it was
        j = n
        slots: dict[str, str] = {}
        slot_costs: dict[str, float] = {}
        chosen: list[tuple[str, ...]] = []
        for e, arg in zip(reversed(x.elements), reversed(back), strict=True):
            i = int(arg[j])
            alt = spans[e].choice[i][j]
            chosen.append(alt)
            if e.slot is not None:
                slots[e.slot] = " ".join(alt)
                slot_costs[e.slot] = round(float(spans[e].cost[i, j]), 4)
            j = i
        sentence = tuple(w for alt in reversed(chosen) for w in alt)
        return Parse(x.intent, slots, sentence, round(float(cost[n]), 4), words, slot_costs)


def sentence_cost(heard: Sequence[str], sentence: Sequence[str]) -> float:
    """The edit cost between words heard and one sentence (as in :meth:`nearest`)."""
    heard = tuple(heard)
    drop = [FILLER_DROP_COST if w in _FILLERS else DROP_COST for w in heard]
    return _edit_row(tuple(sentence), heard, 0, drop, unbounded=True)[-1]


class _ElementSpans:
    """For one element and one transcript: the cheapest choice over every span words[i:j]
    and its cost (a word edit distance where a substitution costs the sound difference)."""

    def __init__(self, element: Element, words: tuple[str, ...]) -> None:
        n = len(words)
        self.cost = np.full((n + 1, n + 1), np.inf)
        self.choice: list[list[tuple[str, ...]]] = [[()] * (n + 1) for _ in range(n + 1)]
        drop = [FILLER_DROP_COST if w in _FILLERS else DROP_COST for w in words]
        for alt in element.alternatives:
            for i in range(n + 1):
                row = _edit_row(alt, words, i, drop)
                for j, c in enumerate(row, start=i):
                    if c < self.cost[i, j]:
                        self.cost[i, j] = c
                        self.choice[i][j] = alt


def _edit_row(alt: tuple[str, ...], words: tuple[str, ...], start: int,
              drop: Sequence[float], unbounded: bool = False) -> list[float]:
    """Edit costs of ``alt`` against words[start:j] for every j >= start (spans at most
    three words longer than the choice, unless unbounded)."""
    stop = len(words) if unbounded else min(len(words), start + len(alt) + 3)
    width = stop - start
    prev = [0.0] * (width + 1)
    for j in range(1, width + 1):
        prev[j] = prev[j - 1] + drop[start + j - 1]
    for a in alt:
        cur = [prev[0] + MISSING_COST] + [0.0] * width
        for j in range(1, width + 1):
            w = words[start + j - 1]
            cur[j] = min(prev[j] + MISSING_COST, cur[j - 1] + drop[start + j - 1],
                         prev[j - 1] + word_cost(w, a))
        prev = cur
    return prev
