"""What the live camera view draws: objects, skeleton and pointing ray in image pixels.

Everything is computed in the world thread from base-frame quantities, projected through
the camera's pinhole intrinsics and T_base_camera (camera optical frame -> base frame).
Pure numpy: no MuJoCo here, so perception's objects can be drawn the same way later.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.fusion.deictic import point_to_ray_distance
from nmm_hri.messages import CameraIntrinsics, PointingRay, SceneObject

# bones drawn between skeleton joints (names from the simulated human / MediaPipe style)
BONES: tuple[tuple[str, str], ...] = (
    ("left_shoulder", "right_shoulder"), ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_wrist"), ("right_wrist", "right_index"),
    ("left_shoulder", "left_elbow"), ("left_elbow", "left_wrist"),
    ("left_shoulder", "left_hip"), ("right_shoulder", "right_hip"), ("left_hip", "right_hip"),
    ("nose", "left_eye"), ("nose", "right_eye"),
)

POINTING_MAX_DISTANCE_M = 0.20  # as fusion's max_distance_m: farther is "pointing at nothing"
POINTING_MIN_ELEVATION = -0.6  # ray z-component below this: the arm is resting, not pointing


@dataclass(frozen=True)
class Projector:
    """Base-frame points -> pixels of an image of size (width, height).

    The image may be rendered smaller than the camera's native size (same field of view):
    the intrinsics are scaled to it."""

    intrinsics: CameraIntrinsics
    T_base_camera: npt.NDArray[np.float64]
    width: int
    height: int

    def project(self, points_base: npt.ArrayLike) -> tuple[npt.NDArray[np.float64],
                                                           npt.NDArray[np.bool_]]:
        """(N, 3) base-frame points -> ((N, 2) pixel coordinates, (N,) in front of camera)."""
        p = np.asarray(points_base, dtype=float).reshape(-1, 3)
        T = np.asarray(self.T_base_camera)
        R, t = T[:3, :3], T[:3, 3]
        pc = (p - t) @ R  # = R^T (p - t): base -> camera optical frame
        k = self.width / self.intrinsics.width
        fx, fy = self.intrinsics.fx * k, self.intrinsics.fy * k
        cx = (self.intrinsics.cx + 0.5) * k - 0.5
        cy = (self.intrinsics.cy + 0.5) * k - 0.5
        z = pc[:, 2]
        front = z > 0.02
        zs = np.where(front, z, 1.0)
        uv = np.stack([fx * pc[:, 0] / zs + cx, fy * pc[:, 1] / zs + cy], axis=1)
        return uv, front


def box_corners(obj: SceneObject) -> npt.NDArray[np.float64]:
    """(8, 3) corners of an object's upright bounding box (width_m wide, height_m tall)."""
    x, y, z = obj.position
    hw, hh = obj.width_m / 2.0, obj.height_m / 2.0
    return np.array([[x + sx * hw, y + sy * hw, z + sz * hh]
                     for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def pointed_object(ray: PointingRay | None, objects: Sequence[SceneObject],
                   max_distance_m: float = POINTING_MAX_DISTANCE_M) -> tuple[str | None, float]:
    """The object nearest the ray now (Eq. 1), if the arm is raised and one is near enough."""
    if ray is None or ray.direction[2] < POINTING_MIN_ELEVATION or not objects:
        return None, float("inf")
    best, best_d = None, float("inf")
    for o in objects:
        d = point_to_ray_distance(ray, o.position)
        if d < best_d:
            best, best_d = o.id, d
    if best_d > max_distance_m:
        return None, best_d
    return best, best_d


def ray_end(ray: PointingRay, table_z: float = 0.0, max_len_m: float = 1.6
            ) -> npt.NDArray[np.float64]:
    """Where the ray meets the table plane (or max_len_m along it)."""
    o = np.asarray(ray.origin, dtype=np.float64)
    u = np.asarray(ray.direction, dtype=np.float64)
    length = max_len_m
    if u[2] < -1e-6:
        length = min(max_len_m, (table_z - o[2]) / u[2])
    end: npt.NDArray[np.float64] = o + max(length, 0.0) * u
    return end


def _r(v: float) -> float:
    return round(float(v), 1)


def overlay(projector: Projector, objects: Sequence[SceneObject],
            joints: Mapping[str, Sequence[float]], ray: PointingRay | None,
            pointed: str | None) -> dict[str, Any]:
    """JSON-able overlay for one frame: boxes, skeleton, ray, in pixels of the sent image."""
    boxes = []
    for o in objects:
        uv, front = projector.project(box_corners(o))
        if not front.all():
            continue
        (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
        boxes.append({"id": o.id, "cls": o.cls, "colour": o.colour,
                      "box": [_r(u0), _r(v0), _r(u1), _r(v1)], "pointed": o.id == pointed})
    names = list(joints)
    skel: dict[str, list[float]] = {}
    if names:
        uv, front = projector.project([joints[n] for n in names])
        skel = {n: [_r(a), _r(b)] for n, (a, b), f in zip(names, uv, front, strict=True) if f}
    bones = [[a, b] for a, b in BONES if a in skel and b in skel]
    ray_px = None
    if ray is not None:
        uv, front = projector.project(np.stack([np.asarray(ray.origin), ray_end(ray)]))
        if front.all():
            ray_px = [[_r(uv[0, 0]), _r(uv[0, 1])], [_r(uv[1, 0]), _r(uv[1, 1])]]
    return {"w": projector.width, "h": projector.height, "objects": boxes,
            "skeleton": skel, "bones": bones, "ray": ray_px, "pointed": pointed,
            "pointing": ray is not None and ray.direction[2] >= POINTING_MIN_ELEVATION}


def object_at(boxes: Sequence[Mapping[str, Any]], u: float, v: float, slack_px: float = 12.0
              ) -> str | None:
    """The object whose box contains pixel (u, v) (the smallest, if boxes overlap), else the
    nearest box within slack_px."""
    inside = []
    near: tuple[float, str] | None = None
    for b in boxes:
        u0, v0, u1, v1 = b["box"]
        if u0 <= u <= u1 and v0 <= v <= v1:
            inside.append(((u1 - u0) * (v1 - v0), str(b["id"])))
        else:
            du = max(u0 - u, 0.0, u - u1)
            dv = max(v0 - v, 0.0, v - v1)
            d = float(np.hypot(du, dv))
            if d <= slack_px and (near is None or d < near[0]):
                near = (d, str(b["id"]))
    if inside:
        return min(inside)[1]
    return near[1] if near else None
