"""Deictic resolution: which object does the pointing ray mean (paper Eq. 1)?

d_i = |(r2 - r1) x (r1 - xi_i)| / |r2 - r1|, the distance from object i's position xi_i to
the line through elbow r1 and wrist r2. We use the forward half-line only: an object
behind the pointing hand is not pointed at.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import Candidate, PointingRay, SceneObject, vec3


def point_to_ray_distance(ray: PointingRay, point: Sequence[float]) -> float:
    """Distance (m) from point to the forward half-line of the ray."""
    return float(_distances(ray, np.asarray([point], dtype=float))[0])


def _distances(ray: PointingRay, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Eq. 1 for (N, 3) points at once: |u x v| with u the unit direction, v = p - r1."""
    u = np.asarray(ray.direction)  # unit vector (r2 - r1) / |r2 - r1|
    v = points - np.asarray(ray.origin)
    along = v @ u
    perp = np.linalg.norm(v - along[:, None] * u, axis=1)
    out: npt.NDArray[np.float64] = np.where(along > 0.0, perp, np.linalg.norm(v, axis=1))
    return out


@dataclass(frozen=True)
class DeicticResult:
    object_id: str | None
    candidates: tuple[Candidate, ...]  # nearest first
    rays_used: int
    reason: str  # empty when an object was chosen


def angle_to(ray: PointingRay, point: Sequence[float]) -> float:
    """Angle (rad) between the ray and the direction from its origin to point."""
    v = np.asarray(point, dtype=float) - np.asarray(ray.origin)
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        return 0.0
    return float(np.arccos(np.clip(np.asarray(ray.direction) @ v / n, -1.0, 1.0)))


def resolve_deictic(
    rays: Sequence[PointingRay],
    objects: Sequence[SceneObject],
    *,
    max_distance_m: float,
    min_separation: float = 3.0,
) -> DeicticResult:
    """Choose the object the rays point at; say why not when none or two are near.

    Candidates are reported with their Eq. 1 distance to the consensus ray (the median ray
    of the window). The choice itself is by angle from the elbow, because pointing noise is
    angular: in metres, an object nearer the hand looks nearer the ray under noise.
    The choice is ambiguous unless, frame by frame, the best object is nearer in angle
    than the runner-up by min_separation standard errors (a paired t statistic).
    If any ray is marked still, only still rays count (a steady arm is the intended one).
    """
    rays = [r for r in rays if np.all(np.isfinite(r.origin)) and np.all(np.isfinite(
        r.direction))]  # (a tracker glitch: a NaN frame says nothing)
    if not rays:
        return DeicticResult(None, (), 0, "I did not see you point when you said it")
    if not objects:
        return DeicticResult(None, (), len(rays), "there is no such object on the table")
    still = [r for r in rays if r.still]
    used = still or list(rays)
    origin = np.median(np.array([r.origin for r in used]), axis=0)
    direction = np.median(np.array([r.direction for r in used]), axis=0)
    if float(np.linalg.norm(direction)) < 1e-9:
        return DeicticResult(None, (), len(used), "your pointing was too unsteady to follow")
    consensus = PointingRay(used[-1].t, vec3(origin), vec3(direction))
    points = np.array([o.position for o in objects], dtype=float)
    v = points - origin
    cosines = (v @ np.asarray(consensus.direction)) / np.maximum(np.linalg.norm(v, axis=1),
                                                                  1e-9)
    angles = np.arccos(np.clip(cosines, -1.0, 1.0))
    distances = _distances(consensus, points)
    order = [int(i) for i in np.argsort(angles)]
    candidates = tuple(Candidate(objects[i].id, round(float(distances[i]), 4)) for i in order)
    best = candidates[0]
    if best.distance_m > max_distance_m or angles[order[0]] > np.pi / 2:
        return DeicticResult(
            None, candidates[:3], len(used),
            f"you pointed at nothing I know: the nearest, {best.object_id}, is "
            f"{best.distance_m * 100:.0f} cm from where you pointed",
        )
    if len(order) > 1 and not _clearly_better(used, objects[order[0]], objects[order[1]],
                                              min_separation):
        return DeicticResult(
            None, candidates[:2], len(used),
            f"you pointed between {best.object_id} and {candidates[1].object_id}",
        )
    return DeicticResult(best.object_id, candidates[:3], len(used), "")


def _clearly_better(rays: Sequence[PointingRay], best: SceneObject, second: SceneObject,
                    min_separation: float) -> bool:
    """Is the pointing, frame by frame, on best's side of the bisector between the two?

    Each ray's direction is projected on the arc from best to second (as seen from the
    elbow); best wins if the mean projection is below half the separation by at least
    min_separation standard errors.
    """
    origin = np.median(np.array([r.origin for r in rays]), axis=0)
    b = np.asarray(best.position) - origin
    s = np.asarray(second.position) - origin
    if min(float(np.linalg.norm(b)), float(np.linalg.norm(s))) < 1e-9:
        return False  # the elbow on an object: no side to tell
    b /= np.linalg.norm(b)
    s /= np.linalg.norm(s)
    separation = float(np.arccos(np.clip(b @ s, -1.0, 1.0)))
    e = s - (s @ b) * b
    if float(np.linalg.norm(e)) < 1e-9:
        return False  # exactly behind one another: nothing tells them apart
    e /= np.linalg.norm(e)
    dirs = np.array([r.direction for r in rays])
    proj = np.arctan2(dirs @ e, dirs @ b)  # angle along the arc, 0 at best
    margin = separation / 2.0 - float(proj.mean())
    if len(proj) < 3:  # too few frames for statistics: demand a clear 2 degree margin
        return bool(margin > np.radians(2.0))
    stderr = float(proj.std(ddof=1)) / np.sqrt(len(proj))
    return bool(margin > min_separation * max(stderr, 1e-6))
