"""The interaction methods compared on the same trials: ours and three baselines.

Each method turns a task script (fragments with the object pointed at) into what the user
produces (words, rays, keystrokes or gestures) with its timing. The baselines' time models
are stated here, not measured:
- voice only: the user names every object in words: its class, its colour where another
  of its class differs, its place where others look the same ("the second cup from the
  left");
- typed text: the same words typed at 1.8 characters per second (an older novice typist)
  with 1.0 s to think before each fragment;
- gesture code: one memorised gesture per action, two per object (point + confirm), two per
  metric, one to execute; 1.2 s per gesture + 0.4 s transition + 0.6 s recall each, and a
  2% chance that the recogniser misreads any one gesture.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from nmm_hri.messages import SceneState
from nmm_hri.vocabulary import default_vocabulary, split_tokens

TYPING_CHARS_PER_S = 1.8
TYPING_THINK_S = 1.0
GESTURE_S = 1.2 + 0.4 + 0.6
GESTURE_ERROR = 0.02
METHODS = ("ours", "voice_only", "typed_text", "gesture_code")


ORDINAL_WORDS = ("first", "second", "third", "fourth", "fifth", "sixth")


def describe(scene: SceneState, object_id: str) -> str:
    """The shortest unambiguous spoken description of an object: "the cup", "the red cup",
    or, among alike ones, its place from the user's left (-y) or right: "the leftmost cup",
    "the second cup from the right"."""
    obj = scene.get(object_id)
    if obj is None:
        return "the thing"
    same_class = [o for o in scene.objects if o.cls == obj.cls]
    if len(same_class) == 1:
        return f"the {obj.cls}"
    alike = sorted((o for o in same_class if o.colour == obj.colour),
                   key=lambda o: o.position[1])
    colour = f"{obj.colour} " if len(alike) < len(same_class) else ""
    if len(alike) == 1:
        return f"the {colour}{obj.cls}"
    i = next(k for k, o in enumerate(alike) if o.id == obj.id)
    from_right = len(alike) - 1 - i
    if i == 0:
        return f"the leftmost {colour}{obj.cls}"
    if from_right == 0:
        return f"the rightmost {colour}{obj.cls}"
    if i <= from_right:
        return f"the {ORDINAL_WORDS[i]} {colour}{obj.cls} from the left"
    return f"the {ORDINAL_WORDS[from_right]} {colour}{obj.cls} from the right"


def verbal_script(script: Sequence[tuple[str, str | None]], scene: SceneState
                  ) -> list[tuple[str, None]]:
    """Replace each pronoun (and its class word) by a verbal description of the target."""
    vocab = default_vocabulary()
    pronouns = set(vocab.control["pronouns"])
    out: list[tuple[str, None]] = []
    for text, target in script:
        if target is None:
            out.append((text, None))
            continue
        tokens = text.split()
        rewritten: list[str] = []
        skip_class = False
        placed = False
        for tok in tokens:
            if tok in pronouns and not placed:
                rewritten.extend(describe(scene, target).split())
                placed = skip_class = True
                continue
            kind = vocab.classify(tok)
            if skip_class and kind is not None and kind[0] == "class":
                skip_class = False
                continue
            rewritten.append(tok)
        if not placed:
            rewritten.extend(describe(scene, target).split())
        out.append((" ".join(rewritten), None))
    return out


@dataclass(frozen=True)
class GestureCode:
    symbols: int
    duration_s: float


def gesture_code(script: Sequence[tuple[str, str | None]]) -> GestureCode:
    vocab = default_vocabulary()
    symbols = 0
    for text, target in script:
        for tok in split_tokens(text):
            kind = vocab.classify(tok)
            if kind is not None and kind[0] == "action":
                symbols += 1
            if kind is not None and kind == ("control", "degrees"):
                symbols += 2
        if target is not None:
            symbols += 2
    symbols += 1  # execute
    return GestureCode(symbols, symbols * GESTURE_S)


def typing_time_s(fragments: Sequence[str]) -> tuple[int, float]:
    chars = sum(len(f) + 1 for f in fragments)
    return chars, chars / TYPING_CHARS_PER_S + TYPING_THINK_S * len(fragments)
