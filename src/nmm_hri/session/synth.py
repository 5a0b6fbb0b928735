"""Scripted sessions: a person says a command and points while saying each pronoun.

Used for the example sessions under examples/, the fusion tests and the clutter benchmark.
Every random choice takes an explicit numpy Generator, so a trial replays from its seed.
Frames: base frame, z = 0 at the table top, the person stands across the table (+x).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import SceneObject, SceneState, vec3
from nmm_hri.vocabulary import split_tokens

RAY_RATE_HZ = 30.0


def default_scene(holding: str | None = None) -> SceneState:
    """The tabletop used by the example sessions (positions within the UR3e's reach)."""
    objects = (
        SceneObject("cup_red", "cup", "red", (0.32, -0.12, 0.045), 0.09, 0.07, True),
        SceneObject("cup_blue", "cup", "blue", (0.30, 0.14, 0.045), 0.09, 0.07, True),
        SceneObject("bowl_green", "bowl", "green", (0.18, -0.30, 0.035), 0.07, 0.15, True),
        SceneObject("bowl_yellow", "bowl", "yellow", (0.16, 0.32, 0.035), 0.07, 0.15, True),
        SceneObject("plate", "plate", "white", (0.42, 0.02, 0.01), 0.02, 0.20),
        SceneObject("bottle", "bottle", "green", (0.40, 0.24, 0.08), 0.16, 0.06, True),
        SceneObject("towel", "towel", "blue", (0.40, -0.26, 0.01), 0.02, 0.07),
        SceneObject("rubbish", "rubbish", "grey", (0.26, 0.00, 0.02), 0.04, 0.05),
        SceneObject("bin", "bin", "black", (-0.05, -0.35, 0.10), 0.20, 0.22, True),
    )
    return SceneState(objects, holding)


def six_cups_scene(spacing_m: float = 0.25, radius_m: float = 0.40) -> SceneState:
    """The paper's clutter layout: six cups, neighbours spacing_m apart, on an arc in reach."""
    step = 2.0 * math.asin(spacing_m / (2.0 * radius_m))  # chord = spacing
    colours = ("red", "blue", "green", "yellow", "white", "orange")
    objects = []
    for i, colour in enumerate(colours):
        angle = (i - 2.5) * step
        objects.append(SceneObject(
            f"cup_{colour}", "cup", colour,
            (radius_m * math.cos(angle), radius_m * math.sin(angle), 0.045), 0.09, 0.07, True,
        ))
    return SceneState(tuple(objects))


@dataclass(frozen=True)
class Person:
    """Where the pointing elbow is, and how the forearm errs.

    noise_deg: per-frame angular noise, RMS over both axes (each axis gets noise/sqrt 2);
    offset_deg: a systematic per-trial offset (people point inaccurately and consistently,
    FACTS.md).
    """

    elbow: tuple[float, float, float] = (1.05, -0.20, 0.40)
    noise_deg: float = 0.0
    offset_deg: float = 0.0

    @staticmethod
    def at_distance(distance_m: float, lateral_m: float = -0.2, **kw: Any) -> Person:
        return Person(elbow=(distance_m, lateral_m, 0.45), **kw)


def _perturb(direction: npt.NDArray[np.float64], angle_x: float, angle_y: float
             ) -> npt.NDArray[np.float64]:
    d = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    out = d + math.tan(angle_x) * u + math.tan(angle_y) * v
    result: npt.NDArray[np.float64] = out / np.linalg.norm(out)
    return result


def pointing_rays(
    person: Person, target: Sequence[float], t_start: float, t_end: float,
    rng: np.random.Generator, *, offset: tuple[float, float] = (0.0, 0.0),
) -> list[dict[str, Any]]:
    """Rays at 30 Hz from t_start to t_end aimed at target, with the person's errors."""
    elbow = np.asarray(person.elbow)
    aim = np.asarray(target, dtype=float) - elbow
    rays = []
    n = max(1, int((t_end - t_start) * RAY_RATE_HZ))
    sigma = math.radians(person.noise_deg) / math.sqrt(2.0)
    for k in range(n):
        t = t_start + k / RAY_RATE_HZ
        d = _perturb(aim, offset[0] + rng.normal(0, sigma), offset[1] + rng.normal(0, sigma))
        rays.append({"t": round(t, 4), "origin": [float(x) for x in elbow],
                     "direction": [round(float(x), 6) for x in d]})
    return rays


def scripted_session(
    scene: SceneState,
    script: Sequence[tuple[str, str | None]],
    *,
    person: Person | None = None,
    rng: np.random.Generator | None = None,
    word_jitter_s: float = 0.0,
    word_s: float = 0.32,
    gap_s: float = 0.08,
    point_before_s: float = 0.5,
    point_after_s: float = 0.7,
    description: str = "",
    expect: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A session dict (the JSON format) for a script of (words, target object id or None).

    Each fragment's words are spoken in order; when a fragment has a target, the person
    points at it from point_before_s before its first word to point_after_s after its last.
    Words are reported word_jitter_s (uniform) off their true times, as an ASR would.
    """
    person = person or Person()
    rng = rng or np.random.default_rng(0)
    offset_rad = math.radians(person.offset_deg)
    phase = rng.uniform(0, 2 * math.pi)
    offset = (offset_rad * math.cos(phase), offset_rad * math.sin(phase))
    words: list[dict[str, Any]] = []
    spans: list[tuple[float, float, str]] = []  # (first word start, last word end, target)
    t = 0.3
    for text, target in script:
        fragment_start = t
        for token in text.split():
            true_start = t
            t += word_s
            shift = float(rng.uniform(-word_jitter_s, word_jitter_s)) if word_jitter_s else 0.0
            start = max(0.0, true_start + shift)
            words.append({"text": token, "t_start": round(start, 4),
                          "t_end": round(start + word_s, 4)})
            t += gap_s
        if target is not None:
            if scene.get(target) is None:
                raise ValueError(f"script points at {target!r}, not in the scene")
            spans.append((fragment_start, t - gap_s, target))
        t += 0.25  # a short pause between fragments: speech is fragmented
    rays: list[dict[str, Any]] = []
    for i, (start, end, target) in enumerate(spans):
        # one arm: hand over from one target to the next halfway between the fragments
        lo = start - point_before_s
        hi = end + point_after_s
        if i > 0:
            lo = max(lo, (spans[i - 1][1] + start) / 2.0)
        if i + 1 < len(spans):
            hi = min(hi, (end + spans[i + 1][0]) / 2.0)
        obj = scene.get(target)
        assert obj is not None
        rays.extend(pointing_rays(person, obj.position, max(0.0, lo), hi, rng, offset=offset))
    session: dict[str, Any] = {
        "format": "nmm-hri-session",
        "version": 1,
        "description": description,
        "scene": [scene_object_json(o) for o in scene.objects],
        "robot": {"holding": scene.holding},
        "words": words,
        "rays": rays,
    }
    if expect is not None:
        session["expect"] = expect
    return session


def scene_object_json(o: SceneObject) -> dict[str, Any]:
    return {"id": o.id, "class": o.cls, "colour": o.colour,
            "position": [round(x, 4) for x in vec3(o.position)],
            "height": o.height_m, "width": o.width_m, "container": o.is_container}


def count_words(script: Sequence[tuple[str, str | None]]) -> int:
    return sum(len(split_tokens(text)) for text, _ in script)
