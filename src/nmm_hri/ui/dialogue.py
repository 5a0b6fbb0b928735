"""Answering the system's question: a tap or a word picks one of the candidates.

A command that came back CLARIFY is fused again with the answer as a deictic selection:
the ambiguous slot gets a tap (a slot without a pronoun first gets a "this"), and every
other pronoun keeps the object chosen for it the first time. Pure logic, no threads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from nmm_hri.messages import CommandSequence, SceneState, SubCommand, Word
from nmm_hri.vocabulary import Vocabulary, default_vocabulary, split_tokens


@dataclass(frozen=True)
class Question:
    """What the page asks: the text, and the objects the answer can choose from."""

    text: str
    candidates: tuple[str, ...]
    subcommand: int  # index in the sequence of the sub-command being asked about


def question_for(sequence: CommandSequence) -> Question | None:
    """The first sub-command that needs an object, with its candidates."""
    for i, sub in enumerate(sequence.subcommands):
        if sub.object_id is None and sub.candidates:
            return Question(sequence.reason, tuple(c.object_id for c in sub.candidates), i)
    if sequence.subcommands and any(s.object_id is None and s.pronoun for s in
                                    sequence.subcommands):
        i = next(i for i, s in enumerate(sequence.subcommands)
                 if s.object_id is None and s.pronoun)
        return Question(sequence.reason, (), i)
    return None


def answer_object(text: str, candidates: Sequence[str], scene: SceneState,
                  vocabulary: Vocabulary | None = None) -> str | None:
    """The candidate a spoken/typed answer names ("the red one", "blue", "cup_red")."""
    vocab = vocabulary or default_vocabulary()
    tokens = split_tokens(text)
    raw = text.strip().lower()
    for c in candidates:
        if c.lower() in raw.split():
            return c
    colours = {v for t in tokens if (k := vocab.classify(t)) and k[0] == "colour"
               for v in [k[1]]}
    classes = {v for t in tokens if (k := vocab.classify(t)) and k[0] == "class" for v in [k[1]]}
    if not colours and not classes:
        return None
    pool = [o for o in scene.objects if o.id in candidates] if candidates else list(scene.objects)
    pool = [o for o in pool if (not colours or o.colour in colours)
            and (not classes or o.cls in classes)]
    return pool[0].id if len(pool) == 1 else None


def _answers(kind: str) -> frozenset[str]:
    """The yes or no words of the vocabulary in use (vocabulary.toml's [answers])."""
    return frozenset(default_vocabulary().answers.get(kind, ()))


def is_yes(text: str) -> bool:
    tokens = split_tokens(text)
    return bool(tokens) and tokens[0] in _answers("yes") and not (set(tokens) & _answers("no"))


def is_no(text: str) -> bool:
    return bool(set(split_tokens(text)) & _answers("no"))


def _pronouns(vocab: Vocabulary) -> frozenset[str]:
    return frozenset(vocab.control.get("pronouns", ()))


def resolve_with(words: Sequence[Word], taps: Sequence[tuple[float, str]],
                 sequence: CommandSequence, sub_index: int, object_id: str,
                 vocabulary: Vocabulary | None = None
                 ) -> tuple[list[Word], list[tuple[float, str]]]:
    """Words and taps that, fused again, choose object_id for sub-command sub_index.

    Taps are matched to pronouns in order, so each pronoun before and after the answered
    one keeps the object chosen for it (its tap, or what pointing chose)."""
    vocab = vocabulary or default_vocabulary()
    pronouns = _pronouns(vocab)
    sub = sequence.subcommands[sub_index]
    new_words = list(words)
    target_t: float | None = sub.pronoun_t
    if target_t is None:
        at = _insertion_point(new_words, sub, vocab, pronouns)
        nxt = new_words[at] if at < len(new_words) else None
        prev = new_words[at - 1] if at > 0 else None
        if nxt is not None:
            t = nxt.t_start - 1e-4
            if prev is not None:
                t = max(t, prev.t_end)
        else:
            t = prev.t_end + 1e-4 if prev is not None else 0.0
        new_words.insert(at, Word("this", t, t))
        target_t = t
    chosen = {s.pronoun_t: s.object_id for s in sequence.subcommands
              if s.pronoun_t is not None and s.object_id is not None}
    pronoun_times = sorted(w.t_start for w in new_words
                           if any(tok in pronouns for tok in split_tokens(w.text)))
    tap_t = [t for t, _ in sorted(taps)]
    new_taps: list[tuple[float, str]] = []
    for i, t in enumerate(pronoun_times):
        obj = object_id if abs(t - target_t) < 1e-9 else chosen.get(t)
        if obj is None:
            break
        new_taps.append((tap_t[i] if i < len(tap_t) else t, obj))
    # keep the taps strictly ordered as the pronouns are
    ordered = [(float(i), obj) for i, (_, obj) in enumerate(new_taps)]
    return new_words, ordered


def _insertion_point(words: Sequence[Word], sub: SubCommand, vocab: Vocabulary,
                     pronouns: frozenset[str]) -> int:
    """Where "this" goes for a sub-command without a pronoun: before its class word (and
    its colour word), else after its action word."""
    prev_token: str | None = None
    if sub.cls is not None:
        for i, w in enumerate(words):
            tok = split_tokens(w.text)
            kind = vocab.classify(tok[0]) if tok else None
            if kind == ("class", sub.cls) and prev_token not in pronouns:
                j = i
                if j > 0:
                    pk = vocab.classify(split_tokens(words[j - 1].text)[0]) \
                        if split_tokens(words[j - 1].text) else None
                    if pk is not None and pk[0] == "colour":
                        j -= 1
                return j
            prev_token = tok[-1] if tok else prev_token
    action = sub.words[0] if sub.words and sub.words[0] != "(implicit)" else sub.action
    for i, w in enumerate(words):
        if action in split_tokens(w.text):
            return i + 1
    return len(words)
