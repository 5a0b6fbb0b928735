"""Vocabulary repair: what the recogniser heard -> the command words fusion reads.

- A word that is already a command, number or filler word stays as it is.
- Any other word is compared *by sound* with the command words this scene makes possible
  (action words, the scene's class and colour words, pronouns, metric and closing words):
  phone sequences from the CMU dictionary that ships with pocketsphinx, a weighted edit
  distance where similar phones (two vowels, /b/ and /m/, /d/ and /g/) cost less. The
  nearest word within ``max_distance`` wins ("poor" -> pour, "mud" -> mug, "model" -> bottle);
  otherwise the word is passed on unchanged (fusion ignores it).
- Runs of number words become one number ("forty five" -> "45", "ninety" -> "90").

``Word.raw`` keeps what the recogniser heard; ``Word.text`` is the repaired token.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from nmm_hri.messages import Word
from nmm_hri.speech.context import FILLER_WORDS, NUMBER_WORDS, SpeechContext
from nmm_hri.vocabulary import parse_number, split_tokens, understood_words

_VOWELS = frozenset("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
# consonant groups whose members sound alike (place or manner of articulation)
_GROUPS: tuple[frozenset[str], ...] = (
    frozenset("B P M".split()), frozenset("D T N".split()), frozenset("G K NG".split()),
    frozenset("F V TH DH".split()), frozenset("S Z SH ZH".split()),
    frozenset("CH JH SH".split()), frozenset("L R W".split()), frozenset("Y IY".split()),
    frozenset("HH".split()), frozenset("B D G".split()), frozenset("P T K".split()),
)
# spoken forms that the CMU dictionary lacks or ASR spells oddly
_SPELLING = {"ok": "okay", "90°": "90"}
# vowels that sound alike (front high, front low, open/central, back rounded, r-coloured)
_VOWEL_GROUPS: tuple[frozenset[str], ...] = (
    frozenset("IY IH".split()), frozenset("EH AE EY".split()),
    frozenset("AH AA AO AE AW AY".split()), frozenset("AO OW UH UW OY".split()),
    frozenset("ER AH".split()),
)
_SUFFIXES = ("ing", "ed", "es", "s", "d")


@cache
def cmu_dictionary() -> dict[str, tuple[str, ...]]:
    """word -> phones (first pronunciation, stress removed) from pocketsphinx's cmudict."""
    try:
        import pocketsphinx
    except ImportError:
        return {}
    path = Path(pocketsphinx.get_model_path()) / "en-us" / "cmudict-en-us.dict"
    table: dict[str, tuple[str, ...]] = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            parts = line.split()
            if len(parts) < 2 or "(" in parts[0]:
                continue
            table.setdefault(parts[0], tuple(p.rstrip("012") for p in parts[1:]))
    return table


def phones(word: str) -> tuple[str, ...] | None:
    return cmu_dictionary().get(word.lower())


def _sub_cost(a: str, b: str) -> float:
    if a == b:
        return 0.0
    if a in _VOWELS and b in _VOWELS:
        return 0.4 if any(a in g and b in g for g in _VOWEL_GROUPS) else 0.8
    if any(a in g and b in g for g in _GROUPS):
        return 0.6
    return 1.0


def _edit(a: Sequence[str], b: Sequence[str], indel: float = 1.0) -> float:
    prev = [j * indel for j in range(len(b) + 1)]
    for i in range(1, len(a) + 1):
        cur = [i * indel] + [0.0] * len(b)
        for j in range(1, len(b) + 1):
            cur[j] = min(prev[j] + indel, cur[j - 1] + indel,
                         prev[j - 1] + _sub_cost(a[i - 1], b[j - 1]))
        prev = cur
    return prev[-1]


def sound_distance(a: str, b: str) -> float:
    """0 (same sound) .. 1+ (unrelated): phone edit distance / the longer phone count.

    Falls back to letters when a word is not in the dictionary.
    """
    pa, pb = phones(a), phones(b)
    if pa is None or pb is None:
        return _edit(a.lower(), b.lower()) / max(len(a), len(b), 1)
    return _edit(pa, pb) / max(len(pa), len(pb), 1)


@dataclass(frozen=True)
class RepairConfig:
    max_distance: float = 0.25  # accept a sound-alike at most this far
    min_phones: int = 2  # never repair a word shorter than this (too easy to confuse)


class VocabularyRepair:
    """Map recognised words onto the command words of one :class:`SpeechContext`."""

    def __init__(self, context: SpeechContext, config: RepairConfig | None = None) -> None:
        self.context = context
        self.config = config or RepairConfig()
        self._keep = (frozenset(context.all_words) | frozenset(NUMBER_WORDS)
                      | frozenset(FILLER_WORDS) | frozenset(context.vocab.known_words())
                      | understood_words())
        self._targets = tuple(sorted(context.command_words))
        self._memo: dict[str, tuple[str, float]] = {}

    def repair_token(self, token: str) -> tuple[str, float]:
        """(repaired token, sound distance); distance 0 when kept as heard."""
        token = _SPELLING.get(token, token)
        if token in self._keep or token.replace(".", "", 1).isdigit():
            return token, 0.0
        if token in self._memo:
            return self._memo[token]
        for suffix in _SUFFIXES:  # "poured" -> pour, "cups" -> cup: an inflected command word
            stem = token[: -len(suffix)]
            if token.endswith(suffix) and len(stem) >= 3 and stem in self.context.command_words:
                self._memo[token] = (stem, 0.1)
                return stem, 0.1
        best, best_d = token, float("inf")
        p = phones(token)
        if p is None or len(p) >= self.config.min_phones:
            for target in self._targets:
                d = sound_distance(token, target)
                if d < best_d:
                    best, best_d = target, d
        result = (best, best_d) if best_d <= self.config.max_distance else (token, 0.0)
        self._memo[token] = result
        return result

    def repair(self, words: Iterable[Word]) -> list[Word]:
        """Repaired words (one Word per token; number runs merged into one Word)."""
        out: list[Word] = []
        run: list[tuple[str, Word]] = []

        def flush_run() -> None:
            # a run ending in "a"/"and" ("the yellow one a bit", "ninety and"): the filler
            # is no part of the number
            trailing: list[tuple[str, Word]] = []
            while run and run[-1][0] in ("a", "and"):
                trailing.insert(0, run.pop())
            flush_number()
            out.extend(Word(t, w.t_start, w.t_end, w.confidence, w.raw) for t, w in trailing)

        def flush_number() -> None:
            if not run:
                return
            if len(run) >= 2 and run[0][0] == "four" and run[1][0] not in (
                    "hundred", "thousand", "and", "a"):
                # "four two seconds" is no number: the homophone "for" ("for two seconds")
                _, w = run.pop(0)
                out.append(Word("for", w.t_start, w.t_end, w.confidence, w.raw))
            tokens = [t for t, _ in run]
            value = parse_number(tokens) if any(t not in ("a", "and") for t in tokens) else None
            if tokens == ["one"]:  # "this one" is not a number
                value = None
            first, last = run[0][1], run[-1][1]
            if value is None:
                for t, w in run:
                    out.append(Word(t, w.t_start, w.t_end, w.confidence, w.raw))
            else:
                text = str(int(value)) if float(value).is_integer() else f"{value:g}"
                raw = " ".join(dict.fromkeys(w.raw or w.text for _, w in run))
                conf = min(w.confidence for _, w in run)
                out.append(Word(text, first.t_start, last.t_end, conf, raw))
            run.clear()

        for word in words:
            raw = word.raw if word.raw is not None else word.text
            tokens = split_tokens(word.text)
            if not tokens:
                continue
            n = len(tokens)
            span = (word.t_end - word.t_start) / n
            for k, token in enumerate(tokens):
                fixed, dist = self.repair_token(token)
                piece = Word(fixed, word.t_start + k * span, word.t_start + (k + 1) * span,
                             word.confidence * max(0.0, 1.0 - dist), raw)
                is_number = fixed in NUMBER_WORDS or fixed.replace(".", "", 1).isdigit()
                if is_number or (fixed in ("a", "and") and run):
                    run.append((fixed, piece))
                    continue
                flush_run()
                out.append(piece)
        flush_run()
        return self._in_context(out)

    def _in_context(self, words: list[Word]) -> list[Word]:
        """Homophones that only the neighbouring words tell apart, within one fragment:
        a lone "four" with no unit after it is the action "pour" ("Four. Into that bowl."),
        "next two" is "next to", and "at" between an action and an object is "that"
        ("grab at red bottle")."""
        ctx = self.context
        out = list(words)
        for i, w in enumerate(out):
            after = out[i + 1].text if i + 1 < len(out) else None
            before = out[i - 1].text if i > 0 else None
            if w.text == "4" and (w.raw or "").strip(".,!? ").lower() in ("four", "4") and \
                    "pour" in ctx.action_words and not _measures(ctx, after) and \
                    all(x.text != "pour" for x in out[:i]):
                out[i] = Word("pour", w.t_start, w.t_end, w.confidence * 0.8, w.raw)
            elif w.text == "2" and before in ("next", "closer") and \
                    (w.raw or "").strip(".,!? ").lower() == "two" and not _measures(ctx, after):
                out[i] = Word("to", w.t_start, w.t_end, w.confidence, w.raw)
            elif w.text == "at" and before is not None and after is not None and \
                    ctx.keyword_kind(before) == "action" and \
                    (after == "the" or ctx.keyword_kind(after) in ("class", "colour")):
                out[i] = Word("that", w.t_start, w.t_end, w.confidence * 0.8, w.raw)
        return out


def _measures(context: SpeechContext, token: str | None) -> bool:
    """True for a word that gives a number its meaning (a unit, or more of the number)."""
    return token is not None and (token == "°" or token.isdigit() or token in NUMBER_WORDS
                                  or context.keyword_kind(token) == "metric")


@cache
def _repairer(context: SpeechContext) -> VocabularyRepair:
    return VocabularyRepair(context)


def repair_words(words: Iterable[Word], context: SpeechContext | None = None) -> list[Word]:
    """Convenience: repair with a cached repairer for the context (default: whole vocabulary)."""
    return _repairer(context or SpeechContext()).repair(words)
