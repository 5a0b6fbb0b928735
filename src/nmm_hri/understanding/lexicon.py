"""The understanding stage's data: phrases, sound-alikes, repair, cancel and danger words.

Loaded from ``data/understanding.toml`` (or a user's copy); a phrase maps to typed tokens,
so a carer can teach the robot "can I have" = pass without touching code.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources
from pathlib import Path
from typing import Any

from nmm_hri.errors import ActionDefinitionError
from nmm_hri.vocabulary import split_tokens

TOKEN_KINDS = frozenset(("action", "class", "colour", "control", "relation", "superlative",
                         "ordinal", "quantity", "one", "pronoun", "prep", "connector",
                         "repeat"))
Phrase = tuple[str, ...]


@dataclass(frozen=True)
class Lexicon:
    phrases: dict[Phrase, tuple[tuple[str, str], ...]]  # words -> ((kind, value), ...)
    soundalike: dict[str, str]
    respell: dict[str, tuple[str, ...]]  # a dialect spelling -> the words it stands for
    repair: frozenset[Phrase]
    negation: frozenset[Phrase]
    cancel: frozenset[Phrase]
    danger: frozenset[Phrase]
    quantities: dict[str, dict[str, float]]
    fillers: frozenset[str]
    people: frozenset[str] = frozenset()  # "mama", "nan": the person served, said by name

    @cached_property
    def longest(self) -> int:
        sizes = [len(p) for p in (*self.phrases, *self.repair, *self.negation, *self.cancel)]
        return max(sizes, default=1)

    @cached_property
    def action_starts(self) -> frozenset[str]:
        """The first words of the phrases that say an action ("go" of "go home")."""
        return frozenset(p[0] for p, said in self.phrases.items()
                         if any(kind == "action" for kind, _ in said))

    @cached_property
    def phrase_words(self) -> frozenset[str]:
        """Every word that is part of some phrase (never repaired as a mishearing)."""
        return frozenset(w for p in self.phrases for w in p)


def _phrase(text: str) -> Phrase:
    return tuple(split_tokens(text.replace("-", " ")))


def _targets(text: str, where: str) -> tuple[tuple[str, str], ...]:
    out = []
    for part in text.split():
        kind, _, value = part.partition(":")
        if kind not in TOKEN_KINDS:
            raise ActionDefinitionError(
                f"{where}: {part!r} is not a token; expected one of "
                f"{', '.join(sorted(TOKEN_KINDS))} followed by ':' and a name")
        out.append((kind, value))
    return tuple(out)


def parse_lexicon(raw: dict[str, Any], source: str = "understanding.toml") -> Lexicon:
    phrases = {_phrase(k): _targets(str(v), f"{source}: phrases.{k!r}")
               for k, v in raw.get("phrases", {}).items()}
    repair = raw.get("repair", {})

    def phrase_set(values: Any) -> frozenset[Phrase]:
        return frozenset(_phrase(str(v)) for v in values or ())

    quantities = {name: {k: float(v) for k, v in spec.items()}
                  for name, spec in raw.get("quantities", {}).items()}
    return Lexicon(
        phrases=phrases,
        soundalike={str(k): str(v) for k, v in raw.get("soundalike", {}).items()},
        respell={str(k): tuple(str(v).split()) for k, v in raw.get("respell", {}).items()},
        repair=phrase_set(repair.get("markers")),
        negation=phrase_set(repair.get("negation")),
        cancel=phrase_set(raw.get("cancel", {}).get("phrases")),
        danger=phrase_set(raw.get("danger", {}).get("phrases")),
        quantities=quantities,
        fillers=frozenset(str(raw.get("fillers", {}).get("words", "")).split()),
        people=frozenset(str(raw.get("people", {}).get("words", "")).split()),
    )


def load_lexicon(path: Path | None = None) -> Lexicon:
    if path is None:
        text = resources.files("nmm_hri").joinpath("data", "understanding.toml").read_text(
            encoding="utf-8")
    else:
        text = path.read_text(encoding="utf-8")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ActionDefinitionError(f"cannot parse {path or 'understanding.toml'}: {exc}") from exc
    return parse_lexicon(raw, str(path or "understanding.toml"))


@cache
def default_lexicon() -> Lexicon:
    return load_lexicon()
