"""Robot self-filter: which depth points are the robot itself, so an object next to the
arm is not merged with it.

Two implementations of the same idea:

- ``RobotCapsules``: capsules around the UR3e links and the gripper, posed by forward
  kinematics from the joint angles (the same DH chain as ``nmm_hri.robot.kinematics``).
  It needs nothing but the six joint angles, so it runs on a real arm over RTDE as well
  as in simulation. The link sizes are the arm's one outline (``robot/geometry.py``, which the
  simulator builds its geoms from), padded by ``margin_m`` for depth noise and for
  the real arm's covers.
- ``robot_mask_from_segmentation``: in simulation, the exact pixels of the robot bodies
  from MuJoCo's segmentation render (one extra render pass).

``TabletopSegmenter`` takes either: ``self_filter`` (points -> bool) or a pixel mask.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.robot.geometry import UR3E_LINK_CAPSULES
from nmm_hri.robot.kinematics import DH_A, DH_ALPHA, DH_D, dh_transform

F64 = npt.NDArray[np.float64]



def _rz(theta: float) -> F64:
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def link_frames(q: Sequence[float]) -> list[F64]:
    """Base-frame poses (4x4) of the frames ``UR3E_LINK_CAPSULES`` is written in:
    index 0-5 the links after their joints' rotations, 6 the flange, 7 the base."""
    if len(q) < 6:
        raise ValueError(f"need 6 joint angles, got {len(q)}")
    frames: list[F64] = []
    T = np.eye(4)
    for i in range(6):
        frames.append(T @ _rz(float(q[i])))
        T = T @ dh_transform(float(q[i]), DH_D[i], DH_A[i], DH_ALPHA[i])
    frames.append(T)
    frames.append(np.eye(4))
    return frames


@dataclass(frozen=True)
class RobotCapsules:
    """Capsules (p0, p1, radius) around the robot in the base frame; call it as a
    self-filter: (N, 3) base-frame points -> (N,) bool, True where a point is the robot."""

    p0: F64  # (K, 3)
    p1: F64  # (K, 3)
    radius_m: F64  # (K,)

    @classmethod
    def from_joints(cls, q: Sequence[float], margin_m: float = 0.015) -> RobotCapsules:
        """Capsules for the UR3e at joint angles q (6,), radians, padded by margin_m."""
        frames = link_frames(q)
        p0, p1, r = [], [], []
        for k, a, b, radius in UR3E_LINK_CAPSULES:
            T = frames[7] if k == -1 else frames[k]
            p0.append(T[:3, :3] @ np.asarray(a) + T[:3, 3])
            p1.append(T[:3, :3] @ np.asarray(b) + T[:3, 3])
            r.append(radius + margin_m)
        return cls(np.asarray(p0), np.asarray(p1), np.asarray(r))

    def distance(self, points: F64) -> F64:
        """(N,) distance of each point to the nearest capsule's surface (negative inside)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            return np.zeros(0)
        ab = self.p1 - self.p0  # (K, 3)
        ap = pts[:, None, :] - self.p0[None, :, :]  # (N, K, 3)
        denom = np.maximum(np.einsum("kj,kj->k", ab, ab), 1e-12)
        t = np.clip(np.einsum("nkj,kj->nk", ap, ab) / denom, 0.0, 1.0)
        closest = self.p0[None] + t[..., None] * ab[None]
        d = np.linalg.norm(pts[:, None, :] - closest, axis=2) - self.radius_m[None]
        return np.asarray(d.min(axis=1), dtype=np.float64)

    def __call__(self, points: F64) -> npt.NDArray[np.bool_]:
        return np.asarray(self.distance(points) < 0.0, dtype=bool)


def robot_mask_from_segmentation(world: Any, renderer: Any | None = None,
                                 bodies: Sequence[str] | None = None
                                 ) -> npt.NDArray[np.bool_]:
    """(H, W) bool: the pixels of the robot's bodies in the world's RGB-D camera, from
    MuJoCo's segmentation render of a ``SimWorld`` (same camera, same size)."""
    import mujoco

    model = world.model
    cam = world.spec.camera
    own = renderer is None
    r = renderer or mujoco.Renderer(model, cam.height, cam.width)
    try:
        r.enable_segmentation_rendering()
        r.update_scene(world.data, camera="rgbd")
        seg = np.asarray(r.render())
        r.disable_segmentation_rendering()
    finally:
        if own:
            r.close()
    robot_bodies = _robot_body_ids(model, bodies)
    geom = seg[..., 0]
    objtype = seg[..., 1]
    is_geom = (geom >= 0) & (objtype == int(mujoco.mjtObj.mjOBJ_GEOM))
    body = np.where(is_geom, model.geom_bodyid[np.clip(geom, 0, model.ngeom - 1)], -1)
    return np.isin(body, robot_bodies)


def _robot_body_ids(model: Any, bodies: Sequence[str] | None) -> npt.NDArray[np.int64]:
    import mujoco

    if bodies is None:
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
        ids = [b for b in range(model.nbody) if _descends(model, b, root)]
    else:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in bodies]
    return np.asarray(ids, dtype=np.int64)


def _descends(model: Any, b: int, root: int) -> bool:
    while b > 0:
        if b == root:
            return True
        b = int(model.body_parentid[b])
    return False
