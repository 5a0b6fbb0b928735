"""What the recogniser should expect: the command vocabulary narrowed to the current scene.

A :class:`SpeechContext` is built from the action definitions and vocabulary data files
(:mod:`nmm_hri.vocabulary`) and the classes and colours present in the scene. It gives each
backend what it needs: a Whisper prompt, a JSGF grammar for pocketsphinx, a word list, and
the target lexicon of vocabulary repair. Contexts are hashable, so each backend caches
what it derives from one.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

from nmm_hri.vocabulary import Vocabulary, default_vocabulary

# Words users put between command words; recognised and passed on, never repaired.
FILLER_WORDS: tuple[str, ...] = (
    "a", "an", "the", "it", "into", "in", "onto", "on", "to", "of", "and", "then", "now",
    "please", "with", "from", "up", "down", "over", "by", "at", "is", "one", "them", "i",
    "you", "can", "want", "would", "like", "could", "some", "water", "all", "out", "off",
    "again", "also", "okay", "ok", "yes", "no", "my", "your", "just", "let's", "so",
)
NUMBER_WORDS: tuple[str, ...] = (
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen",
    "eighteen", "nineteen", "twenty", "thirty", "forty", "fifty", "sixty", "seventy",
    "eighty", "ninety", "hundred", "half",
)
METRIC_GROUPS: tuple[str, ...] = (
    "slow", "fast", "near", "left", "right", "away", "toward_user", "degrees",
    "centimetres", "seconds", "passes",
)


@dataclass(frozen=True)
class SpeechContext:
    """The words a command in this scene can contain.

    scene_classes / scene_colours: canonical class and colour names present in the scene
    (None: every class or colour of the vocabulary).
    """

    scene_classes: frozenset[str] | None = None
    scene_colours: frozenset[str] | None = None
    vocabulary: Vocabulary | None = None

    @classmethod
    def make(cls, scene_classes: Iterable[str] | None = None,
             scene_colours: Iterable[str] | None = None,
             vocabulary: Vocabulary | None = None) -> SpeechContext:
        return cls(
            frozenset(scene_classes) if scene_classes is not None else None,
            frozenset(scene_colours) if scene_colours is not None else None,
            vocabulary,
        )

    def __hash__(self) -> int:
        return hash((self.scene_classes, self.scene_colours, id(self.vocabulary)))

    @property
    def vocab(self) -> Vocabulary:
        return self.vocabulary or default_vocabulary()

    # ----------------------------------------------------------------- word groups
    @cached_property
    def action_words(self) -> tuple[str, ...]:
        return tuple(w for a in self.vocab.actions.values() for w in a.words)

    @cached_property
    def class_words(self) -> tuple[str, ...]:
        classes = self.vocab.classes
        names = self.scene_classes if self.scene_classes is not None else set(classes)
        names = set(names) | {"table"}  # the table is always there
        return tuple(w for n, info in classes.items() if n in names for w in info.words)

    @cached_property
    def colour_words(self) -> tuple[str, ...]:
        colours = self.vocab.colours
        names = self.scene_colours if self.scene_colours is not None else set(colours)
        return tuple(w for n, words in colours.items() if n in names for w in words)

    @cached_property
    def pronoun_words(self) -> tuple[str, ...]:
        return tuple(self.vocab.control.get("pronouns", ()))

    @cached_property
    def metric_words(self) -> tuple[str, ...]:
        return tuple(w for g in METRIC_GROUPS for w in self.vocab.control.get(g, ())
                     if w.isalpha())

    @cached_property
    def closing_words(self) -> tuple[str, ...]:
        return tuple(w for g in ("finish", "cancel", "stop") for w in self.vocab.control.get(g, ()))

    @cached_property
    def command_words(self) -> frozenset[str]:
        """Every word that means something to fusion (keywords of the benchmark)."""
        return frozenset(self.action_words + self.class_words + self.colour_words
                         + self.pronoun_words + self.metric_words + self.closing_words)

    @cached_property
    def all_words(self) -> tuple[str, ...]:
        """command words + numbers + fillers, de-duplicated, in a stable order."""
        seen: dict[str, None] = {}
        for w in (*sorted(self.command_words), *NUMBER_WORDS, *FILLER_WORDS):
            seen.setdefault(w, None)
        return tuple(seen)

    def keyword_kind(self, token: str) -> str | None:
        """action | class | colour | pronoun | metric | control | number, or None."""
        if token in self.pronoun_words:
            return "pronoun"
        kind = self.vocab.classify(token)
        if kind is not None:
            if kind[0] == "control":
                return "metric" if kind[1] in METRIC_GROUPS else "control"
            return kind[0]
        if token.isdigit() or token in NUMBER_WORDS:
            return "number"
        return None

    # ----------------------------------------------------------------- backend views
    @cached_property
    def whisper_prompt(self) -> str:
        """A short prompt in the style of the commands, naming the scene's things."""
        classes = sorted({self.vocab.classes[c].words[0] for c in self.vocab.classes
                          if self.scene_classes is None or c in self.scene_classes})
        colours = sorted({w[0] for n, w in self.vocab.colours.items()
                          if self.scene_colours is None or n in self.scene_colours})
        actions = [a.words[0] for a in self.vocab.actions.values() if a.words]  # said as phrases
        return (
            f"Robot commands: {', '.join(actions)}. Objects: {', '.join(classes)}. "
            f"Colours: {', '.join(colours)}. Pick this cup, pour into that bowl, "
            "ninety degrees, slowly. Push the plate near here. Finish."
        )

    @cached_property
    def hotwords(self) -> str:
        return " ".join(sorted(set(self.action_words + self.class_words + self.colour_words)))

    def jsgf(self, known: Iterable[str] | None = None) -> str:
        """A JSGF grammar: any sequence of command, number and filler words.

        known: the words the recogniser's dictionary has (others are left out).
        """
        allowed = set(known) if known is not None else None

        def alt(words: Iterable[str]) -> str:
            ws = [w for w in dict.fromkeys(words) if w.isalpha() or "'" in w]
            if allowed is not None:
                ws = [w for w in ws if w in allowed]
            return " | ".join(ws) if ws else "<NULL>"

        return "\n".join([
            "#JSGF V1.0;",
            "grammar command;",
            "public <utterance> = <item>+;",
            "<item> = <action> | <object> | <deictic> | <metric> | <number> | <closing>"
            " | <filler>;",
            f"<action> = {alt(self.action_words)};",
            f"<object> = {alt(self.colour_words + self.class_words)};",
            f"<deictic> = {alt(self.pronoun_words)};",
            f"<metric> = {alt(self.metric_words)};",
            f"<number> = {alt(NUMBER_WORDS)};",
            f"<closing> = {alt(self.closing_words)};",
            f"<filler> = {alt(w for w in FILLER_WORDS if w not in NUMBER_WORDS)};",
            "",
        ])
