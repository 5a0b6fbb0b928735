"""Synthetic RGB-D frames with known answers: a table plane and solid boxes and cylinders,
ray-cast in numpy through pinhole intrinsics (no renderer needed).

Used by the tests (plane fit, segmentation, lifting) and as a stand-in camera.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import CameraIntrinsics, RGBDFrame

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Primitive:
    """A solid standing on the table (z = 0 in the base frame).

    kind: "box" (half sizes hx, hy, rotated by yaw about z) or "cylinder" (radius hx);
    centre (x, y) of its footprint; height in metres; rgb colour 0..255.
    """

    kind: str
    x: float
    y: float
    height: float
    hx: float
    hy: float = 0.0
    yaw: float = 0.0
    rgb: tuple[int, int, int] = (200, 40, 40)
    z0: float = 0.0  # bottom height (0: standing on the table)

    @property
    def width(self) -> float:
        return 2.0 * self.hx if self.kind == "cylinder" else 2.0 * min(self.hx, self.hy)


def look_at(pos: Sequence[float], target: Sequence[float]) -> F64:
    """T_base_camera of an optical-frame camera (x right, y down, z forward) at pos."""
    p = np.asarray(pos, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - p
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, p
    return T


def default_intrinsics(width: int = 640, height: int = 480, fovy_deg: float = 42.5
                       ) -> CameraIntrinsics:
    f = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)


def _hit_box(o: F64, d: F64, p: Primitive) -> F64:
    c, s = math.cos(-p.yaw), math.sin(-p.yaw)
    ox = c * (o[0] - p.x) - s * (o[1] - p.y)
    oy = s * (o[0] - p.x) + c * (o[1] - p.y)
    dx = c * d[:, 0] - s * d[:, 1]
    dy = s * d[:, 0] + c * d[:, 1]
    lo = np.array([-p.hx, -p.hy, p.z0])
    hi = np.array([p.hx, p.hy, p.z0 + p.height])
    oo = np.array([ox, oy, o[2]])
    dd = np.stack([dx, dy, d[:, 2]], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - oo) / dd
        t2 = (hi - oo) / dd
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (tmax >= tmin) & (tmin > 0)
    return np.where(hit, tmin, np.inf)


def _hit_cylinder(o: F64, d: F64, p: Primitive) -> F64:
    ox, oy = o[0] - p.x, o[1] - p.y
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2.0 * (ox * d[:, 0] + oy * d[:, 1])
    c = ox * ox + oy * oy - p.hx * p.hx
    disc = b * b - 4 * a * c
    out = np.full(len(d), np.inf)
    ok = (disc >= 0) & (a > 1e-12)
    t_side = np.where(ok, (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * np.maximum(a, 1e-12)),
                      np.inf)
    z_side = o[2] + t_side * d[:, 2]
    side = ok & (t_side > 0) & (z_side >= p.z0) & (z_side <= p.z0 + p.height)
    out[side] = t_side[side]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_top = (p.z0 + p.height - o[2]) / d[:, 2]
    xt, yt = ox + t_top * d[:, 0], oy + t_top * d[:, 1]
    top = (t_top > 0) & (xt * xt + yt * yt <= p.hx * p.hx)
    out = np.where(top & (t_top < out), t_top, out)
    return out


def render_synthetic(
    primitives: Sequence[Primitive],
    *,
    intrinsics: CameraIntrinsics | None = None,
    T_base_camera: npt.ArrayLike | None = None,
    table_half_extent: tuple[float, float] = (0.6, 0.75),
    table_centre: tuple[float, float] = (0.3, 0.0),
    table_rgb: tuple[int, int, int] = (230, 219, 201),
    t: float = 0.0,
) -> RGBDFrame:
    """Ray-cast a table (a rectangle of the plane z = 0) and solids; background depth 0."""
    K = intrinsics or default_intrinsics()
    T = np.asarray(T_base_camera if T_base_camera is not None
                   else look_at((-0.12, -0.78, 0.78), (0.55, 0.06, 0.12)), dtype=np.float64)
    vv, uu = np.meshgrid(np.arange(K.height), np.arange(K.width), indexing="ij")
    rays_cam = np.stack([(uu.ravel() - K.cx) / K.fx, (vv.ravel() - K.cy) / K.fy,
                         np.ones(uu.size)], axis=1)
    d = rays_cam @ T[:3, :3].T  # base-frame directions with unit optical-axis component
    o = T[:3, 3]
    best = np.full(len(d), np.inf)
    colour = np.zeros((len(d), 3), np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_tab = -o[2] / d[:, 2]
    xt, yt = o[0] + t_tab * d[:, 0], o[1] + t_tab * d[:, 1]
    on_tab = ((t_tab > 0) & (np.abs(xt - table_centre[0]) <= table_half_extent[0])
              & (np.abs(yt - table_centre[1]) <= table_half_extent[1]))
    best[on_tab] = t_tab[on_tab]
    colour[on_tab] = table_rgb
    for p in primitives:
        th = _hit_box(o, d, p) if p.kind == "box" else _hit_cylinder(o, d, p)
        closer = th < best
        best[closer] = th[closer]
        colour[closer] = p.rgb
    # t multiplies a ray whose optical-axis component is 1, so t is the depth z directly
    depth = np.where(np.isfinite(best), best, 0.0).reshape(K.height, K.width)
    shade = 0.85 + 0.15 * np.clip(-d[:, 2] / np.linalg.norm(d, axis=1), 0, 1)
    rgb = np.clip(colour * shade[:, None], 0, 255).reshape(K.height, K.width, 3)
    return RGBDFrame(rgb.astype(np.uint8), depth.astype(np.float32), K, T, t)
