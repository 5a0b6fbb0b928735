"""Shared helpers: a small scene, a command rendered into words + pointing, a scripted backend."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from nmm_hri.fusion import fuse
from nmm_hri.messages import CommandSequence, PointingRay, SceneState, Word
from nmm_hri.planning.llm import (
    BackendError,  # noqa: F401  (re-exported for tests)
    Pointed,
    pointed_from_sequence,
)
from nmm_hri.session.synth import default_scene

ELBOW = (1.05, -0.20, 0.40)
OBJECTS = default_scene().objects  # the example sessions' tabletop


def scene(holding: str | None = None) -> SceneState:
    return SceneState(OBJECTS, holding)


def command(script: Sequence[tuple[str, str | None]], holding: str | None = None
            ) -> tuple[CommandSequence, SceneState, tuple[Pointed, ...]]:
    """Words spoken 0.38 s apart; while a pronoun is said, 30 Hz rays at the fragment's object."""
    sc = scene(holding)
    words: list[Word] = []
    rays: list[PointingRay] = []
    t = 0.3
    for text, target in script:
        obj = sc.get(target) if target else None
        for token in text.split():
            words.append(Word(token, round(t, 4), round(t + 0.3, 4)))
            if obj is not None and token in ("this", "that", "there", "here"):
                aim = np.asarray(obj.position) - np.asarray(ELBOW)
                for k in range(30):
                    rays.append(PointingRay(round(t - 0.3 + k / 30, 4), ELBOW, tuple(aim)))  # type: ignore[arg-type]
            t += 0.38
        t += 0.2
    sequence = fuse(words, rays, OBJECTS)
    return sequence, sc, pointed_from_sequence(sequence)


class ScriptedBackend:
    """An OpenAI-style (non-scoring) backend that replies from a list, recording requests."""

    name = "scripted"
    model = "scripted-1"

    def __init__(self, replies: Sequence[str | Exception]) -> None:
        self.replies = list(replies)
        self.calls: list[dict[str, Any]] = []

    def complete(self, messages: Any, schema: dict[str, Any], max_tokens: int) -> str:
        self.calls.append({"messages": messages, "schema": schema})
        reply = self.replies.pop(0) if self.replies else "{}"
        if isinstance(reply, Exception):
            raise reply
        return reply


def program_dicts(result: Any) -> list[dict[str, Any]] | None:
    return None if result.program is None else [c.as_dict() for c in result.program.steps]


class FlatScorer:
    """A scoring backend that scores every option alike: the candidates' prior decides."""

    name = "flat"
    model = "flat-1"

    def complete(self, messages: Any, schema: dict[str, Any], max_tokens: int) -> str:
        raise AssertionError("a scoring backend is asked to score, not to complete")

    def score(self, messages: Any, options: Sequence[str]) -> list[float]:
        return [0.0] * len(options)
