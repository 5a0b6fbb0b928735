"""Deictic resolution: which object does the pointing ray mean (paper Eq. 1)?

d_i = |(r2 - r1) x (r1 - xi_i)| / |r2 - r1|, the distance from object i's position xi_i to
the line through elbow r1 and wrist r2. We use the forward half-line only: an object
behind the pointing hand is not pointed at.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nmm_hri.messages import Candidate, PointingRay, SceneObject


def point_to_ray_distance(ray: PointingRay, point: Sequence[float]) -> float:
    """Distance (m) from point to the forward half-line of the ray."""
    r1 = np.asarray(ray.origin)
    u = np.asarray(ray.direction)  # unit vector r2 - r1 normalised
    v = np.asarray(point, dtype=float) - r1
    along = float(v @ u)
    if along <= 0.0:
        return float(np.linalg.norm(v))
    return float(np.linalg.norm(np.cross(u, v)))  # Eq. 1 with |u| = 1


@dataclass(frozen=True)
class DeicticResult:
    object_id: str | None
    candidates: tuple[Candidate, ...]  # nearest first
    rays_used: int
    reason: str  # empty when an object was chosen


def resolve_deictic(
    rays: Sequence[PointingRay],
    objects: Sequence[SceneObject],
    *,
    max_distance_m: float,
    ambiguity_margin_m: float,
) -> DeicticResult:
    """Choose the object nearest the rays; say why not when none or two are near.

    Per object, the distance is the median over the rays (robust to a stray frame). If any
    ray is marked still, only still rays count (a steady arm is the intended one).
    """
    if not rays:
        return DeicticResult(None, (), 0, "I did not see you point when you said it")
    if not objects:
        return DeicticResult(None, (), len(rays), "there is no such object on the table")
    still = [r for r in rays if r.still]
    used = still or list(rays)
    points = np.array([o.position for o in objects], dtype=float)  # (N, 3)
    origins = np.array([r.origin for r in used])  # (R, 3)
    dirs = np.array([r.direction for r in used])  # (R, 3)
    v = points[None, :, :] - origins[:, None, :]  # (R, N, 3)
    along = np.einsum("rnk,rk->rn", v, dirs)
    perp = np.linalg.norm(np.cross(dirs[:, None, :], v), axis=2)
    dist = np.where(along > 0.0, perp, np.linalg.norm(v, axis=2))
    median = np.median(dist, axis=0)
    order = np.argsort(median)
    candidates = tuple(Candidate(objects[i].id, round(float(median[i]), 4)) for i in order)
    best = candidates[0]
    if best.distance_m > max_distance_m:
        return DeicticResult(
            None, candidates[:3], len(used),
            f"you pointed at nothing I know: the nearest, {best.object_id}, is "
            f"{best.distance_m * 100:.0f} cm from where you pointed",
        )
    if len(candidates) > 1 and candidates[1].distance_m - best.distance_m < ambiguity_margin_m:
        second = candidates[1]
        return DeicticResult(
            None, candidates[:2], len(used),
            f"you pointed between {best.object_id} and {second.object_id}",
        )
    return DeicticResult(best.object_id, candidates[:3], len(used), "")
