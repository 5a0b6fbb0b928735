"""The command vocabulary, loaded from the editable data files.

Action words come from ``actions.toml`` (the action definitions), classes, colours and
control words from ``vocabulary.toml``. Number words ("ninety", "forty five") are parsed here.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from nmm_hri.errors import ActionDefinitionError

_UNITS = {
    "zero": 0, "oh": 0, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6,
    "seven": 7, "eight": 8, "nine": 9, "ten": 10, "eleven": 11, "twelve": 12,
    "thirteen": 13, "fourteen": 14, "fifteen": 15, "sixteen": 16, "seventeen": 17,
    "eighteen": 18, "nineteen": 19,
}
_TENS = {
    "twenty": 20, "thirty": 30, "forty": 40, "fourty": 40, "fifty": 50, "sixty": 60,
    "seventy": 70, "eighty": 80, "ninety": 90,
}
_DIGITS = re.compile(r"^\d+(\.\d+)?$")
# a place in a row, counted from its start: "the second cup from the left", "the third one"
ORDINAL_INDEX = {"first": 0, "second": 1, "third": 2, "fourth": 3, "fifth": 4, "sixth": 5}
# what a unit word group of vocabulary.toml measures: the program metric it sets
UNIT_METRIC = {"degrees": "angle_deg", "centimetres": "distance_m", "inches": "distance_m",
               "seconds": "hold_s", "passes": "passes"}


def metric_value(unit_group: str, amount: float) -> tuple[str, float | int]:
    """A number said with its unit as the metric it sets: 10 centimetres -> distance_m 0.1,
    inches to the whole centimetre ("about four inches": 10 cm), passes a whole number."""
    metric = UNIT_METRIC[unit_group]
    if unit_group == "inches":
        amount = float(round(amount * 2.54))
    if metric == "distance_m":
        return metric, amount / 100.0
    if metric == "passes":
        return metric, int(amount)
    return metric, amount


def is_number_word(token: str) -> bool:
    return (
        token in _UNITS or token in _TENS or token in ("hundred", "and", "a", "half")
        or token == "thousand" or bool(_DIGITS.match(token))
    )


def parse_number(tokens: list[str]) -> float | None:
    """Parse number tokens: ["ninety"], ["forty", "five"], ["a", "hundred", "and", "twenty"],
    ["45"]. Returns None if the tokens do not form a number."""
    if not tokens:
        return None
    if len(tokens) == 1 and _DIGITS.match(tokens[0]):
        return float(tokens[0])
    total = 0.0
    current = 0.0
    seen = False
    for tok in tokens:
        if _DIGITS.match(tok):
            current += float(tok)
            seen = True
        elif tok in _UNITS:
            if current % 10 or 10 <= current % 100 < 20:
                current -= current % 100  # a restart: "five, five", "ten, twelve"
            current += _UNITS[tok]
            seen = True
        elif tok in _TENS:
            if current % 100:
                current -= current % 100  # a restart: "seventy, seventy", "forty, forty five"
            current += _TENS[tok]
            seen = True
        elif tok == "hundred":
            current = (current or 1.0) * 100.0
            seen = True
        elif tok == "thousand":
            total += (current or 1.0) * 1000.0
            current = 0.0
            seen = True
        elif tok == "half":
            current += 0.5
            seen = True
        elif tok in ("and", "a"):
            continue
        else:
            return None
    total += current
    return total if seen else None


def normalise_token(text: str) -> str:
    """Lower-case and strip punctuation around a word ("That," -> "that")."""
    text = text.strip().lower().replace("’", "'")
    return re.sub(r"^[^\w°]+|[^\w°]+$", "", text)


def split_tokens(text: str) -> list[str]:
    """Split an ASR word (which may hold "90°" or "forty-five") into tokens."""
    text = text.replace("-", " ").replace("°", " ° ")
    return [t for t in (normalise_token(p) for p in text.split()) if t]


@dataclass(frozen=True)
class ActionDefinition:
    name: str
    words: tuple[str, ...]
    object_role: str  # none | grasp | target | contact | area
    needs_held: bool
    defaults: dict[str, Any]
    description: str
    steps: tuple[dict[str, Any], ...]

    @property
    def needs_object(self) -> bool:
        return self.object_role in ("grasp", "target", "contact")

    @property
    def takes(self) -> frozenset[str]:
        """The metrics the action uses: its defaults and the $names in its skill steps."""
        return frozenset(self.defaults) | frozenset(
            v[1:] for step in self.steps for v in step.values()
            if isinstance(v, str) and v.startswith("$"))

    @property
    def tools(self) -> frozenset[str]:
        """The classes the action fetches itself (`$scene.towel` in its steps): "clean the
        table with the towel" names the towel, but it is no object of the command."""
        return frozenset(str(v).removeprefix("$scene.") for step in self.steps
                         for v in step.values() if str(v).startswith("$scene."))


@dataclass(frozen=True)
class ClassInfo:
    name: str
    words: tuple[str, ...]
    container: bool = False
    surface: bool = False
    poured: bool = False  # its contents are what is moved ("the milk in the bowl" is a pour)
    fixed: bool = False  # furniture: never what is picked ("the tallest thing" is no bin)


@dataclass(frozen=True)
class Vocabulary:
    actions: dict[str, ActionDefinition]
    classes: dict[str, ClassInfo]
    colours: dict[str, tuple[str, ...]]
    control: dict[str, tuple[str, ...]]
    speeds_m_s: dict[str, float]
    # the answers to a yes/no question ("yes", "no"): words of the dialogue, not commands
    answers: dict[str, tuple[str, ...]] = field(default_factory=dict)
    _lookup: dict[str, tuple[str, str]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        table: dict[str, tuple[str, str]] = {}
        for group, words in self.control.items():
            for w in words:
                table[w] = ("control", group)
        for name, colour_words in self.colours.items():
            for w in colour_words:
                table[w] = ("colour", name)
        for name, info in self.classes.items():
            for w in info.words:
                table[w] = ("class", name)
        for name, action in self.actions.items():
            for w in action.words:
                if w in table and table[w][0] != "control":
                    raise ActionDefinitionError(
                        f"action word {w!r} of {name!r} is already a {table[w][0]} word"
                    )
                table[w] = ("action", name)
        object.__setattr__(self, "_lookup", table)

    def classify(self, token: str) -> tuple[str, str] | None:
        """("action"|"class"|"colour"|"control", name) for a known token, else None."""
        return self._lookup.get(token)

    def known_words(self) -> list[str]:
        return sorted(self._lookup)

    def is_container_class(self, cls: str) -> bool:
        info = self.classes.get(cls)
        return bool(info and info.container)

    def is_surface_class(self, cls: str) -> bool:
        info = self.classes.get(cls)
        return bool(info and info.surface)


def _data_text(name: str) -> str:
    return resources.files("nmm_hri").joinpath("data").joinpath(name).read_text(encoding="utf-8")


@cache
def _understanding_data() -> dict[str, Any]:
    return tomllib.loads(_data_text("understanding.toml"))


@cache
def understood_words() -> frozenset[str]:
    """Every single word that the understanding stage's data (``understanding.toml``) reads:
    its phrases, fillers, dialect spellings, markers and the words its sound-alikes become.
    The recogniser's sound repair leaves these as heard ("a bit" is no "bin"), so that the
    reading sees what was said; the misheard words of its [soundalike] table are not among
    them."""
    raw = _understanding_data()
    repair = raw.get("repair", {})
    texts: list[str] = [*raw.get("phrases", {}), *raw.get("respell", {}),
                        *map(str, raw.get("respell", {}).values()),
                        *map(str, raw.get("soundalike", {}).values()),
                        str(raw.get("fillers", {}).get("words", "")),
                        *repair.get("markers", ()), *repair.get("negation", ()),
                        *raw.get("cancel", {}).get("phrases", ()),
                        *raw.get("danger", {}).get("phrases", ())]
    words = {w for text in texts for w in split_tokens(text)}
    return frozenset(words - set(raw.get("soundalike", {})))


def _parse_actions(raw: dict[str, Any], source: str) -> dict[str, ActionDefinition]:
    actions: dict[str, ActionDefinition] = {}
    for name, spec in raw.get("actions", {}).items():
        where = f"{source}: actions.{name}"
        if not isinstance(spec, dict):
            raise ActionDefinitionError(f"{where} must be a table")
        role = spec.get("object", "none")
        if role not in ("none", "grasp", "target", "contact", "area"):
            raise ActionDefinitionError(
                f"{where}.object must be none, grasp, target, contact or area; got {role!r}"
            )
        steps = spec.get("steps")
        if not isinstance(steps, list) or not steps:
            raise ActionDefinitionError(f"{where}.steps must be a non-empty list of skill calls")
        for i, step in enumerate(steps):
            if not isinstance(step, dict) or "skill" not in step:
                raise ActionDefinitionError(f"{where}.steps[{i}] needs a 'skill' key")
        words = spec.get("words", [name])
        actions[name] = ActionDefinition(
            name=name,
            words=tuple(str(w).lower() for w in words),
            object_role=role,
            needs_held=bool(spec.get("needs_held", False)),
            defaults=dict(spec.get("defaults", {})),
            description=str(spec.get("description", "")),
            steps=tuple(steps),
        )
    return actions


def load_vocabulary(actions_path: Path | None = None, vocabulary_path: Path | None = None
                    ) -> Vocabulary:
    """Load the vocabulary from the packaged data files, or from user-edited copies."""
    actions_text = actions_path.read_text() if actions_path else _data_text("actions.toml")
    vocab_text = vocabulary_path.read_text() if vocabulary_path else _data_text("vocabulary.toml")
    try:
        actions_raw = tomllib.loads(actions_text)
        vocab_raw = tomllib.loads(vocab_text)
    except tomllib.TOMLDecodeError as exc:
        raise ActionDefinitionError(f"cannot parse the action or vocabulary file: {exc}") from exc
    classes = {
        name: ClassInfo(
            name=name,
            words=tuple(spec.get("words", [name])),
            container=bool(spec.get("container", False)),
            surface=bool(spec.get("surface", False)),
            poured=bool(spec.get("poured", False)),
            fixed=bool(spec.get("fixed", False)),
        )
        for name, spec in vocab_raw.get("classes", {}).items()
    }
    speeds = {k: float(v) for k, v in actions_raw.get("speeds", {}).items()}
    # a user's vocabulary written before [answers] existed keeps the packaged yes/no words
    answers_raw = vocab_raw.get("answers") or \
        tomllib.loads(_data_text("vocabulary.toml")).get("answers", {})
    return Vocabulary(
        actions=_parse_actions(actions_raw, str(actions_path or "actions.toml")),
        classes=classes,
        colours={k: tuple(v) for k, v in vocab_raw.get("colours", {}).items()},
        control={k: tuple(v) for k, v in vocab_raw.get("words", {}).items()},
        answers={k: tuple(str(w).lower() for w in v) for k, v in answers_raw.items()},
        speeds_m_s=speeds,
    )


# the files default_vocabulary() reads: (actions, vocabulary), None for the packaged one
_data_files: list[Path | None] = [None, None]


def use_data_files(actions_path: Path | None, vocabulary_path: Path | None) -> Vocabulary:
    """Make user copies of actions.toml / vocabulary.toml (None: the packaged file) what
    default_vocabulary() returns from now on, once they load; the command line does it
    before any stage reads the vocabulary (nmm_hri.system.use_config)."""
    vocabulary = load_vocabulary(actions_path, vocabulary_path)
    _data_files[:] = [actions_path, vocabulary_path]
    default_vocabulary.cache_clear()
    return vocabulary


@cache
def default_vocabulary() -> Vocabulary:
    return load_vocabulary(*_data_files)
