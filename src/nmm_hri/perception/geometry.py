"""Camera geometry on aligned RGB-D frames: back-projection, frames, plane fitting, lifting.

Conventions: the camera optical frame has x right, y down, z forward (as in
``RGBDFrame``); ``T_base_camera`` maps camera points into the robot base frame. Pixel
coordinates (u, v) are (column, row) with the centre of the top-left pixel at (0, 0).
Arrays of points are (N, 3) float64 in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import CameraIntrinsics

F64 = npt.NDArray[np.float64]


def pixel_grid(intrinsics: CameraIntrinsics, step: int = 1) -> tuple[
        npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """Row and column indices (each (H//step, W//step)) of a subsampled pixel grid."""
    rows = np.arange(0, intrinsics.height, step, dtype=np.int32)
    cols = np.arange(0, intrinsics.width, step, dtype=np.int32)
    vv, uu = np.meshgrid(rows, cols, indexing="ij")
    return vv, uu


def backproject(u: npt.ArrayLike, v: npt.ArrayLike, z: npt.ArrayLike,
                intrinsics: CameraIntrinsics) -> F64:
    """Pixels (u, v) at depth z (metres along the optical axis) -> (N, 3) camera points."""
    uu = np.asarray(u, dtype=np.float64).ravel()
    vv = np.asarray(v, dtype=np.float64).ravel()
    zz = np.asarray(z, dtype=np.float64).ravel()
    x = (uu - intrinsics.cx) / intrinsics.fx * zz
    y = (vv - intrinsics.cy) / intrinsics.fy * zz
    return np.stack([x, y, zz], axis=1)


def transform_points(T: npt.ArrayLike, points: npt.ArrayLike) -> F64:
    """Apply a (4, 4) rigid transform to (N, 3) points."""
    T = np.asarray(T, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out: F64 = p @ T[:3, :3].T + T[:3, 3]
    return out


def invert_transform(T: npt.ArrayLike) -> F64:
    T = np.asarray(T, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def project_points(points_base: npt.ArrayLike, intrinsics: CameraIntrinsics,
                   T_base_camera: npt.ArrayLike) -> tuple[F64, F64]:
    """Base-frame points -> (uv (N, 2) pixels, depth z (N,) metres; <= 0 behind the camera)."""
    pc = transform_points(invert_transform(T_base_camera), points_base)
    z = pc[:, 2]
    safe = np.where(np.abs(z) < 1e-9, 1e-9, z)
    u = intrinsics.fx * pc[:, 0] / safe + intrinsics.cx
    v = intrinsics.fy * pc[:, 1] / safe + intrinsics.cy
    return np.stack([u, v], axis=1), z


def depth_at(depth_m: npt.NDArray[np.float32], u: float, v: float, radius_px: int = 3,
             *, min_valid: int = 3, max_range_m: float = 10.0) -> float | None:
    """Median of the valid depths in a (2r+1)^2 window around (u, v); None if too few.

    Robust to holes (zeros, NaN) and to a few pixels of the background leaking in.
    """
    h, w = depth_m.shape
    ui, vi = int(round(u)), int(round(v))
    if not (0 <= ui < w and 0 <= vi < h):
        return None
    win = depth_m[max(0, vi - radius_px): vi + radius_px + 1,
                  max(0, ui - radius_px): ui + radius_px + 1]
    vals = win[np.isfinite(win) & (win > 0.0) & (win < max_range_m)]
    if vals.size < min_valid:
        return None
    return float(np.median(vals))


@dataclass(frozen=True)
class Plane:
    """The plane n . p + offset = 0 with unit normal n; signed height(p) = n . p + offset."""

    normal: tuple[float, float, float]
    offset: float
    inliers: int = 0
    rms_m: float = 0.0

    def height(self, points: npt.ArrayLike) -> F64:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out: F64 = p @ np.asarray(self.normal) + self.offset
        return out

    def z_at(self, x: float, y: float) -> float:
        """z of the plane at (x, y) (the plane must not be vertical)."""
        nx, ny, nz = self.normal
        return -(nx * x + ny * y + self.offset) / nz


def _plane_from_points(p: F64) -> tuple[F64, float] | None:
    n = np.cross(p[1] - p[0], p[2] - p[0])
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        return None
    n = n / norm
    return n, -float(n @ p[0])


def refine_plane(points: F64) -> tuple[F64, float]:
    """Least-squares plane through (N >= 3) points (smallest singular vector)."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[2]
    return n, -float(n @ c)


def fit_plane_ransac(
    points: npt.ArrayLike,
    *,
    threshold_m: float = 0.008,
    iterations: int = 200,
    up: npt.ArrayLike = (0.0, 0.0, 1.0),
    max_tilt_deg: float = 20.0,
    rng: np.random.Generator | None = None,
) -> tuple[Plane, npt.NDArray[np.bool_]] | None:
    """RANSAC plane among (N, 3) points whose normal is within max_tilt_deg of `up`.

    Returns the refined plane (normal oriented towards `up`) and the inlier mask, or None
    when there are too few points or no plane passes the tilt test.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 30:
        return None
    rng = rng or np.random.default_rng(0)
    up_v = np.asarray(up, dtype=np.float64)
    up_v = up_v / np.linalg.norm(up_v)
    cos_tilt = float(np.cos(np.radians(max_tilt_deg)))
    best_count = 0
    best: tuple[F64, float] | None = None
    sample = rng.integers(0, len(pts), size=(iterations, 3))
    for idx in sample:
        model = _plane_from_points(pts[idx])
        if model is None:
            continue
        n, d = model
        if abs(float(n @ up_v)) < cos_tilt:
            continue
        count = int(np.count_nonzero(np.abs(pts @ n + d) < threshold_m))
        if count > best_count:
            best_count, best = count, (n, d)
    if best is None:
        return None
    n, d = best
    for _ in range(2):  # refine on the inliers, then re-select them
        mask = np.abs(pts @ n + d) < threshold_m
        if np.count_nonzero(mask) < 3:
            return None
        n, d = refine_plane(pts[mask])
    if float(n @ up_v) < 0.0:
        n, d = -n, -d
    mask = np.abs(pts @ n + d) < threshold_m
    rms = float(np.sqrt(np.mean((pts[mask] @ n + d) ** 2)))
    plane = Plane((float(n[0]), float(n[1]), float(n[2])), float(d), int(mask.sum()), rms)
    return plane, mask


def point_line_distance(points: npt.ArrayLike, origin: npt.ArrayLike,
                        direction: npt.ArrayLike) -> F64:
    """The paper's Eq. 1: distance of each point to the line through origin along direction."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    return np.asarray(np.linalg.norm(np.cross(p - o, d), axis=1), dtype=np.float64)


def angle_between_deg(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    va = np.asarray(a, dtype=np.float64)
    vb = np.asarray(b, dtype=np.float64)
    c = float(va @ vb / (np.linalg.norm(va) * np.linalg.norm(vb)))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
