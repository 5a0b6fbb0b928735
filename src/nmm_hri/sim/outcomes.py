"""Physical outcome judges: did the skill do what was asked, judged from the simulation?

Each judge reads the SimWorld's truth after (or while) a skill ran and returns an Outcome
with a plain-words reason.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import Floats
from nmm_hri.robot.kinematics import Q_HOME, fk_tool
from nmm_hri.sim.world import SimWorld


@dataclass(frozen=True)
class Outcome:
    ok: bool
    reason: str
    value: float | None = None


def _xy(world: SimWorld, oid: str) -> npt.NDArray[np.float64]:
    lo, hi = world.object_aabb(oid)
    return np.asarray((lo[:2] + hi[:2]) / 2.0)


def judge_home(world: SimWorld, tol_m: float = 0.01) -> Outcome:
    d = float(np.linalg.norm(world.tcp_pose()[:3, 3] - fk_tool(Q_HOME)[:3, 3]))
    return Outcome(d <= tol_m, f"the tool is {d * 1000:.0f} mm from home", d)


def judge_pick(world: SimWorld, oid: str, min_lift_m: float = 0.05) -> Outcome:
    held = world.held_object()
    lo, _ = world.object_aabb(oid)
    if held != oid:
        return Outcome(False, f"{oid} is not in the gripper (holding {held or 'nothing'})")
    if lo[2] < min_lift_m:
        return Outcome(False, f"{oid} is held but only {lo[2] * 100:.0f} cm above the table")
    return Outcome(True, f"{oid} is held {lo[2] * 100:.0f} cm above the table", float(lo[2]))


def judge_on(world: SimWorld, oid: str, target: str) -> Outcome:
    """oid rests upright on or in target, and the gripper let go."""
    if world.held_object() == oid:
        return Outcome(False, f"{oid} is still in the gripper")
    if not world.upright(oid):
        return Outcome(False, f"{oid} fell over")
    d = float(np.linalg.norm(_xy(world, oid) - _xy(world, target)))
    t_lo, t_hi = world.object_aabb(target)
    o_lo, _ = world.object_aabb(oid)
    radius = 0.5 * float(min(t_hi[0] - t_lo[0], t_hi[1] - t_lo[1]))
    if d > radius:
        return Outcome(False, f"{oid} is {d * 100:.0f} cm from the middle of {target}, off it",
                       d)
    if o_lo[2] > t_hi[2] + 0.01:
        return Outcome(False, f"{oid} is not resting on {target}", d)
    return Outcome(True, f"{oid} stands upright on {target}, {d * 100:.1f} cm off centre", d)


def judge_at(world: SimWorld, oid: str, xy: Sequence[float], tol_m: float = 0.03) -> Outcome:
    if world.held_object() == oid:
        return Outcome(False, f"{oid} is still in the gripper")
    if not world.upright(oid):
        return Outcome(False, f"{oid} fell over")
    lo, _ = world.object_aabb(oid)
    d = float(np.linalg.norm(_xy(world, oid) - np.asarray(xy[:2])))
    if lo[2] > 0.01:
        return Outcome(False, f"{oid} is not on the table")
    return Outcome(d <= tol_m, f"{oid} is {d * 100:.1f} cm from where it should be", d)


def judge_hand_over(world: SimWorld, oid: str, min_x_m: float = 0.22) -> Outcome:
    """Set down upright on the user's side of the reach (x >= min_x_m; the hand-over spots
    are 0.36-0.42 m out, within 48 degrees of the user's direction)."""
    if world.held_object() == oid:
        return Outcome(False, f"{oid} is still in the gripper")
    xy = _xy(world, oid)
    lo, _ = world.object_aabb(oid)
    ok = bool(xy[0] >= min_x_m and lo[2] < 0.01 and world.upright(oid))
    return Outcome(ok, f"{oid} stands {xy[0] * 100:.0f} cm towards the user", float(xy[0]))


def judge_in(world: SimWorld, oid: str, container: str) -> Outcome:
    """oid lies inside container (e.g. rubbish in the bin)."""
    lo, hi = world.object_aabb(oid)
    centre = (lo + hi) / 2.0
    inside = world.points_inside(container, centre[None, :]) == 1
    if world.held_object() == oid:
        return Outcome(False, f"{oid} is still in the gripper")
    return Outcome(inside, f"{oid} is {'in' if inside else 'not in'} {container}")


def water_inside(world: SimWorld, container: str, source: str | None = None) -> int:
    pts = world.water_positions(source) if source else world.all_water_positions()
    return world.points_inside(container, pts)


def judge_pour(world: SimWorld, source: str, target: str, n_before: int,
               min_ratio: float = 0.6) -> Outcome:
    """The share of the water that was in `source` now in `target`."""
    n = water_inside(world, target, source)
    ratio = n / n_before if n_before else 0.0
    return Outcome(ratio >= min_ratio and n_before > 0,
                   f"{n} of {n_before} water drops went into {target} ({ratio:.0%})", ratio)


def judge_push(world: SimWorld, oid: str, start_xy: Floats,
               direction_xy: Floats, distance_m: float) -> Outcome:
    """Moved along the direction by at least half the distance, not far off the line."""
    if not world.upright(oid):
        return Outcome(False, f"{oid} fell over")
    u = np.asarray(direction_xy, dtype=float)
    u /= float(np.linalg.norm(u))
    delta = _xy(world, oid) - np.asarray(start_xy[:2])
    along = float(delta @ u)
    across = float(abs(delta[0] * u[1] - delta[1] * u[0]))
    ok = along >= 0.5 * distance_m and across <= max(0.04, 0.5 * distance_m)
    return Outcome(ok, f"{oid} moved {along * 100:.1f} cm the right way and {across * 100:.1f} "
                       "cm sideways", along)


def judge_near(world: SimWorld, oid: str, target: str, max_gap_m: float = 0.07) -> Outcome:
    if not world.upright(oid):
        return Outcome(False, f"{oid} fell over")
    a_lo, a_hi = world.object_aabb(oid)
    b_lo, b_hi = world.object_aabb(target)
    d = float(np.linalg.norm(_xy(world, oid) - _xy(world, target)))
    ra = 0.5 * float(min(a_hi[0] - a_lo[0], a_hi[1] - a_lo[1]))
    rb = 0.5 * float(min(b_hi[0] - b_lo[0], b_hi[1] - b_lo[1]))
    gap = d - ra - rb
    return Outcome(gap <= max_gap_m, f"{oid} is {max(gap, 0.0) * 100:.1f} cm from {target}", gap)


@dataclass
class TraceRecorder:
    """Records an object's position every `every` physics steps (a SimWorld step hook)."""

    oid: str
    every: int = 10
    points: list[tuple[float, float, float, float]] = field(default_factory=list)
    _n: int = 0

    def __call__(self, world: SimWorld) -> None:
        self._n += 1
        if self._n % self.every == 0:
            lo, hi = world.object_aabb(self.oid)
            c = (lo + hi) / 2.0
            self.points.append((world.time, float(c[0]), float(c[1]), float(lo[2])))


def judge_wipe(trace: Sequence[tuple[float, float, float, float]], centre: Floats,
               amplitude_m: float, passes: int, surface_z: float = 0.0) -> Outcome:
    """The towel went back and forth over the area, touching it: at least `passes` strokes
    of 80% of the planned length with the towel's bottom within 1.5 cm of the surface."""
    pts = [(x, y) for _, x, y, z in trace if z <= surface_z + 0.015
           and math.hypot(x - centre[0], y - centre[1]) <= amplitude_m * 1.6 + 0.02]
    if len(pts) < 4:
        return Outcome(False, "the towel never lay on the area", 0.0)
    arr = np.asarray(pts)
    # project on the main stroke axis; a stroke goes from one end zone to the other
    c = arr - arr.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    s = c @ vt[0]
    s = s - (s.max() + s.min()) / 2.0
    reach = 0.6 * amplitude_m
    if s.max() - s.min() < 1.2 * amplitude_m:
        return Outcome(False, f"the towel moved only {(s.max() - s.min()) * 100:.1f} cm over "
                       "the area", 0.0)
    zones = [1 if v > reach else -1 for v in s if abs(v) > reach]
    strokes = sum(1 for a, b in itertools.pairwise(zones) if a != b)
    ok = strokes >= passes
    return Outcome(ok, f"the towel made {strokes} strokes over the area (asked {passes})",
                   float(strokes))
