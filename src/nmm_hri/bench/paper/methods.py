"""The interaction methods compared on the same trials: ours and three baselines.

Each method turns a task script (fragments with the object pointed at) into what the user
produces (words, rays, keystrokes or gestures) with its timing. The baselines' time models
are stated here, not measured:
- voice only: the user names every object in words (colour and class: "the red cup");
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


def describe(scene: SceneState, object_id: str) -> str:
    """The shortest unambiguous spoken description of an object: "the cup" / "the red cup"."""
    obj = scene.get(object_id)
    if obj is None:
        return "the thing"
    same_class = [o for o in scene.objects if o.cls == obj.cls]
    if len(same_class) == 1:
        return f"the {obj.cls}"
    return f"the {obj.colour} {obj.cls}"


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
