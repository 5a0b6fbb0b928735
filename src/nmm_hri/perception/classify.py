"""Object class from geometry (and a little colour), without learned weights.

Each class has a prototype: typical height, width (short side) and length (long side)
in metres, a footprint shape and whether its top is open. A measurement takes the class
of the nearest prototype in log-size space plus shape penalties. The prototypes are the
simulated scene's objects (sim/scene.py ``KINDS``) widened to ordinary kitchen items;
edit ``PROTOTYPES`` (or pass your own) for other objects.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from nmm_hri.perception.objects import ObjectMeasurement


@dataclass(frozen=True)
class Prototype:
    cls: str
    height_m: float
    width_m: float
    length_m: float
    shape: str  # "round" | "rect" | "any"
    hollow: bool | None  # None: either
    colours: tuple[str, ...] = ()  # colours that make this class likelier (a small bonus)


PROTOTYPES: tuple[Prototype, ...] = (
    Prototype("cup", 0.09, 0.07, 0.07, "round", True),
    Prototype("bowl", 0.055, 0.14, 0.14, "round", True),
    Prototype("plate", 0.015, 0.17, 0.17, "round", False),
    Prototype("bottle", 0.15, 0.06, 0.06, "round", None),
    Prototype("box", 0.20, 0.07, 0.19, "rect", False),
    Prototype("towel", 0.025, 0.055, 0.10, "rect", False),
    Prototype("rubbish", 0.035, 0.04, 0.04, "any", False),
    Prototype("bin", 0.12, 0.16, 0.16, "rect", True, ("black", "grey")),
)

SHAPE_PENALTY = 0.8
HOLLOW_PENALTY = 0.35
COLOUR_BONUS = 0.1


def class_scores(m: ObjectMeasurement, prototypes: tuple[Prototype, ...] = PROTOTYPES
                 ) -> dict[str, float]:
    """Distance of a measurement to each class prototype (lower is better)."""
    out: dict[str, float] = {}
    for p in prototypes:
        d = (abs(math.log(max(m.height_m, 1e-3) / p.height_m)) * 1.2
             + abs(math.log(max(m.width_m, 1e-3) / p.width_m))
             + abs(math.log(max(m.length_m, 1e-3) / p.length_m)))
        if p.shape != "any" and p.shape != m.shape:
            d += SHAPE_PENALTY
        if p.hollow is not None and p.hollow != m.hollow:
            d += HOLLOW_PENALTY
        if m.colour in p.colours:
            d -= COLOUR_BONUS
        out[p.cls] = min(out.get(p.cls, math.inf), d)
    return out


def classify(m: ObjectMeasurement, prototypes: tuple[Prototype, ...] = PROTOTYPES
             ) -> tuple[str, float]:
    """(class, confidence in [0, 1]) for one measurement."""
    scores = class_scores(m, prototypes)
    ranked = sorted(scores.items(), key=lambda kv: kv[1])
    best, d0 = ranked[0]
    d1 = ranked[1][1] if len(ranked) > 1 else d0 + 1.0
    confidence = float(1.0 - math.exp(-max(d1 - d0, 0.0) * 2.0)) * math.exp(-max(d0, 0.0))
    return best, confidence


def is_container(cls: str, containers: Mapping[str, bool] | None = None) -> bool:
    if containers is not None:
        return bool(containers.get(cls, False))
    from nmm_hri.vocabulary import default_vocabulary

    return default_vocabulary().is_container_class(cls)
