"""Object layouts: named ones and seeded random ones, all within the UR3e's reach.

The verifier's workspace is 0.15-0.48 m from the base; objects are kept between 0.22 m
and 0.44 m so the fingers around them stay inside it too. Every random choice comes from
``numpy.random.default_rng(seed)``, so a layout is reproducible from its seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from nmm_hri.errors import NmmHriError
from nmm_hri.motion.skills import radial_yaw  # objects lie as the grasps approach them
from nmm_hri.sim.scene import KINDS, PlacedObject, SceneSpec

MIN_RADIUS_M = 0.20
MAX_RADIUS_M = 0.44
FINGER_CLEARANCE_M = 0.05  # free space between footprints so a finger fits between
# The UR3e's shoulder housing (joint 2, 0.07-0.17 m out from the base axis, 5.7 cm radius,
# 0.095-0.21 m high) swings round with the base joint: anything taller than its underside
# must keep its footprint this far from the base axis (0.18 m + the verifier's 1 cm arm
# clearance + 1 cm).
SHOULDER_SWEEP_R = 0.20
SHOULDER_HOUSING_LOW_Z = 0.08
WATER_PER_CUP = 10
WATER_IN_BOTTLE = 8

# (id, class, colour, water spheres)
STANDARD_OBJECTS: tuple[tuple[str, str, str, int], ...] = (
    ("bin", "bin", "black", 0),
    ("bowl_green", "bowl", "green", 0),
    ("bowl_yellow", "bowl", "yellow", 0),
    ("plate", "plate", "white", 0),
    ("cup_red", "cup", "red", WATER_PER_CUP),
    ("cup_blue", "cup", "blue", WATER_PER_CUP),
    ("bottle", "bottle", "orange", WATER_IN_BOTTLE),
    ("towel", "towel", "pink", 0),
    ("rubbish", "rubbish", "brown", 0),
)


class LayoutError(NmmHriError):
    """An unknown layout name, or no valid random layout was found."""




def default_layout(seed: int = 0) -> SceneSpec:
    """A fixed, uncluttered table used by the demo (seed is ignored)."""
    del seed
    at = {
        # found by searching seeded layouts for one where every scenario of the demo
        # verifies (tall things clear of the shoulder sweep, room to tilt over the bowls)
        "bin": (0.24, 0.31),
        "bowl_green": (0.16, -0.22),
        "bowl_yellow": (0.35, -0.09),
        "plate": (0.02, -0.42),
        "cup_red": (0.36, 0.09),
        "cup_blue": (0.01, 0.28),
        "bottle": (-0.01, -0.26),
        "towel": (0.01, 0.44),
        "rubbish": (0.19, 0.06),
    }
    objs = tuple(
        PlacedObject(oid, cls, colour, *at[oid], yaw=radial_yaw(*at[oid]), water=water)
        for oid, cls, colour, water in STANDARD_OBJECTS
    )
    return SceneSpec(objs)


def six_cups_layout(seed: int = 0) -> SceneSpec:
    """The paper's clutter test: six cups, neighbours about 25 cm apart (inner arc of
    radius 0.25 m at -60, 0, 60 degrees: chords 0.25 m; three cups on an outer arc of
    radius 0.45 m at -30, 30 and 90 degrees: 0.265 m from their inner neighbours)."""
    del seed
    colours = ("red", "blue", "green", "yellow", "white", "orange")
    spots = [(0.25, -60.0), (0.25, 0.0), (0.25, 60.0), (0.45, -30.0), (0.45, 30.0),
             (0.45, 90.0)]
    objs = []
    for colour, (r, deg) in zip(colours, spots, strict=True):
        a = math.radians(deg)
        x, y = r * math.cos(a), r * math.sin(a)
        objs.append(PlacedObject(f"cup_{colour}", "cup", colour, x, y, water=0))
    return SceneSpec(tuple(objs))


def random_layout(seed: int = 0, *, objects: tuple[tuple[str, str, str, int], ...]
                  = STANDARD_OBJECTS, max_tries: int = 4000) -> SceneSpec:
    """Seeded random positions within reach with room for the fingers between objects."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        placed: list[PlacedObject] = []
        ok = True
        for oid, cls, colour, water in objects:
            kind = KINDS[cls]
            fr = kind.footprint_radius
            for _ in range(max_tries // 50):
                r_lo = max(MIN_RADIUS_M, 0.08 + fr)
                r_hi = MAX_RADIUS_M - (0.03 if cls == "bin" else 0.0)
                r = float(rng.uniform(r_lo, r_hi))
                # the tall bin stays out of the arm's own sweep near its sides
                a_max = math.radians(60 if cls == "bin" else 95)
                a = float(rng.uniform(-a_max, a_max))
                x, y = r * math.cos(a), r * math.sin(a)
                if x < -0.05:
                    continue
                if kind.height > SHOULDER_HOUSING_LOW_Z and r - fr < SHOULDER_SWEEP_R:
                    continue  # the shoulder housing would sweep it
                if all(math.hypot(x - p.x, y - p.y) >= fr + p.kind.footprint_radius
                       + FINGER_CLEARANCE_M for p in placed):
                    placed.append(PlacedObject(oid, cls, colour, x, y, yaw=radial_yaw(x, y),
                                               water=water))
                    break
            else:
                ok = False
                break
        if ok:
            return SceneSpec(tuple(placed))
    raise LayoutError(f"no random layout with room for every object was found (seed {seed})")


LAYOUTS: dict[str, Callable[[int], SceneSpec]] = {
    "default": default_layout,
    "six_cups": six_cups_layout,
    "random": random_layout,
}


def make_layout(name: str, seed: int = 0) -> SceneSpec:
    """A named layout ("default", "six_cups", "random"); the seed drives random ones."""
    try:
        factory = LAYOUTS[name]
    except KeyError:
        raise LayoutError(f"no layout {name!r}; layouts are: {', '.join(sorted(LAYOUTS))}"
                          ) from None
    return factory(seed)
