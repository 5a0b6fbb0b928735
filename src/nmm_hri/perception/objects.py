"""Objects on the table from one RGB-D frame, with no learned weights.

1. Back-project the (subsampled) depth image and move the points into the base frame.
2. Fit the table plane with RANSAC among points inside the workspace box, its normal near
   the base frame's up axis.
3. Keep the points standing on the table (a few millimetres to ``max_object_height_m``
   above it, inside the table's footprint and the arm's reach, away from the robot base).
4. Cluster them on a top-view occupancy grid (connected components).
5. Measure each cluster: footprint (circle or rectangle, whichever fits the convex hull),
   height above the plane, bounding-box centre in the base frame (the paper's xi, h, b);
   name its colour (HSV after an exposure correction against the table) and classify it
   from its geometry (``classify.py``).
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from nmm_hri.messages import RGBDFrame
from nmm_hri.perception.colour import exposure_gain, name_colour
from nmm_hri.perception.geometry import (
    Plane,
    backproject,
    fit_plane_ransac,
)

F64 = npt.NDArray[np.float64]
# A self-filter: (N, 3) base-frame points -> (N,) bool, True where the point is the robot.
SelfFilter = Callable[[F64], npt.NDArray[np.bool_]]
# A capsule (segment start, segment end, radius) in the base frame, metres.
Capsule = tuple[Sequence[float], Sequence[float], float]


class TableStatus(enum.StrEnum):
    OK = "ok"
    NO_DEPTH = "no_depth"  # (almost) no valid depth pixels
    NO_TABLE = "no_table"  # no horizontal plane in the workspace
    EMPTY = "empty"  # a table, nothing on it


@dataclass(frozen=True)
class TabletopConfig:
    """Tunable numbers of the tabletop segmenter (metres, base frame)."""

    pixel_step: int = 2  # use every n-th pixel of each row and column
    depth_smoothing_px: int = 5  # bilateral filter of the depth first (0: none) ...
    depth_smoothing_sigma_m: float = 0.02  # ... averaging depths this close
    max_range_m: float = 4.0  # depth beyond this is ignored
    workspace_min: tuple[float, float, float] = (-0.30, -0.80, -0.25)
    workspace_max: tuple[float, float, float] = (0.95, 0.80, 0.45)
    plane_threshold_m: float = 0.006
    plane_iterations: int = 150
    plane_max_points: int = 6000
    min_object_height_m: float = 0.006  # points lower than this above the plane are table
    max_object_height_m: float = 0.40
    base_exclusion_radius_m: float = 0.11  # the robot's own base stands here
    max_reach_m: float = 0.70  # cluster centres farther than this from the base are ignored
    grid_m: float = 0.004  # top-view clustering grid
    merge_gap_cells: int = 1  # clusters closer than this many cells are one object
    # ... and this many along the camera's viewing direction, where a surface seen at a
    # grazing angle (a container's rim) is sampled sparsely
    merge_gap_along_view_cells: int = 3
    min_points: int = 25
    min_cell_neighbours: int = 2  # occupied cells in a point's 3x3 (itself too) to shape it
    lone_point_max_height_m: float = 0.015  # a point this low with no neighbour is noise
    min_width_m: float = 0.02
    max_width_m: float = 0.45
    table_margin_m: float = 0.01  # objects must stand inside the table's footprint
    height_gap_m: float = 0.03  # a vertical gap this big splits what stands from what hovers
    max_floating_m: float = 0.02  # a cluster's lowest point must be this close to the table
    reference_table_value: float = 0.9  # HSV V the exposure correction brings the table to
    robot_mask_grow_px: int = 2  # a robot pixel mask is grown by this (mixed edge pixels)


@dataclass(frozen=True, eq=False)
class ObjectMeasurement:
    """One object as measured in one frame (base frame, metres).

    position: bounding-box centre; footprint_xy / yaw_rad: the top-view centre and the
    direction of the rectangle's long side; shape: "round" or "rect"; hollow: the centre
    of the top view is lower than its rim (an open vessel); pixels: (K, 2) int (row, col)
    of the frame pixels that belong to it.
    """

    position: tuple[float, float, float]
    height_m: float
    width_m: float
    length_m: float
    shape: str
    hollow: bool
    colour: str
    n_points: int
    yaw_rad: float = 0.0
    pixels: npt.NDArray[np.int32] = field(default_factory=lambda: np.zeros((0, 2), np.int32),
                                          repr=False)

    @property
    def bbox_px(self) -> tuple[int, int, int, int]:
        """(u0, v0, u1, v1) pixel bounding box (inclusive) in the full-resolution frame."""
        if len(self.pixels) == 0:
            return (0, 0, 0, 0)
        v0, u0 = self.pixels.min(axis=0)
        v1, u1 = self.pixels.max(axis=0)
        return (int(u0), int(v0), int(u1), int(v1))


@dataclass(frozen=True)
class TabletopResult:
    status: TableStatus
    objects: tuple[ObjectMeasurement, ...]
    plane: Plane | None
    message: str = ""


class TabletopSegmenter:
    """Table plane + the objects standing on it, from an RGBDFrame."""

    def __init__(self, config: TabletopConfig | None = None,
                 self_filter: SelfFilter | None = None, seed: int = 0) -> None:
        self.config = config or TabletopConfig()
        self.self_filter = self_filter
        self._rng = np.random.default_rng(seed)
        self._last_plane: Plane | None = None
        self._ray_cache: tuple[object, F64, F64] | None = None

    def segment(self, frame: RGBDFrame, exclude: Sequence[Capsule] = (), *,
                self_filter: SelfFilter | None = None,
                robot_mask: npt.NDArray[np.bool_] | None = None) -> TabletopResult:
        """Objects on the table; points inside any `exclude` capsule (p0, p1, radius_m),
        base frame, are ignored (the user's forearm and hand over the table), and so are
        the robot's own points: those `self_filter` (this call's, else the segmenter's)
        marks, and the pixels of `robot_mask` ((H, W) bool, True on the robot)."""
        cfg = self.config
        step = max(1, cfg.pixel_step)
        depth = _denoise_depth(frame.depth_m, cfg.depth_smoothing_px,
                               cfg.depth_smoothing_sigma_m)[::step, ::step]
        rows = np.arange(0, frame.intrinsics.height, step)[: depth.shape[0]]
        cols = np.arange(0, frame.intrinsics.width, step)[: depth.shape[1]]
        valid = np.isfinite(depth) & (depth > 0.05) & (depth < cfg.max_range_m)
        if np.count_nonzero(valid) < 0.02 * valid.size:
            return TabletopResult(TableStatus.NO_DEPTH, (), None,
                                  "no depth: the depth image is (nearly) empty")
        vi, ui = np.nonzero(valid)
        v_px, u_px = rows[vi], cols[ui]
        rays, origin = self._rays(frame, rows, cols)
        pts = origin + rays[vi, ui] * depth[vi, ui, None].astype(np.float64)
        lo, hi = np.asarray(cfg.workspace_min), np.asarray(cfg.workspace_max)
        inside = np.all((pts >= lo) & (pts <= hi), axis=1)
        pts, v_px, u_px = pts[inside], v_px[inside], u_px[inside]
        plane = self._fit_plane(pts)
        if plane is None:
            return TabletopResult(TableStatus.NO_TABLE, (), None,
                                  "no table: no horizontal surface in the workspace")
        height = plane.height(pts)
        on_table = np.abs(height) < cfg.plane_threshold_m
        table_xy = pts[on_table, :2]
        tmin = np.percentile(table_xy, 0.5, axis=0) - cfg.table_margin_m
        tmax = np.percentile(table_xy, 99.5, axis=0) + cfg.table_margin_m
        radial = np.hypot(pts[:, 0], pts[:, 1])
        cand = ((height > cfg.min_object_height_m) & (height < cfg.max_object_height_m)
                & np.all((pts[:, :2] >= tmin) & (pts[:, :2] <= tmax), axis=1)
                & (radial > cfg.base_exclusion_radius_m))
        for p0, p1, radius in exclude:
            if np.any(cand):
                idx = np.nonzero(cand)[0]
                inside_capsule = _capsule_distance(pts[idx], p0, p1) < radius
                cand[idx[inside_capsule]] = False
        if robot_mask is not None and np.any(cand):
            mask = np.asarray(robot_mask, dtype=bool)
            if mask.shape != frame.depth_m.shape:
                raise ValueError(f"robot_mask must be {frame.depth_m.shape}, got {mask.shape}")
            if cfg.robot_mask_grow_px > 0:
                k = 2 * cfg.robot_mask_grow_px + 1
                mask = cv2.dilate(mask.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
            cand &= ~mask[v_px, u_px]
        sf = self_filter or self.self_filter
        if sf is not None and np.any(cand):
            idx = np.nonzero(cand)[0]
            robot = np.asarray(sf(pts[idx]), dtype=bool)
            cand[idx[robot]] = False
        gain = exposure_gain(frame.colour[v_px[on_table], u_px[on_table]],
                             cfg.reference_table_value)
        objects = self._cluster(frame, pts[cand], height[cand], v_px[cand], u_px[cand],
                                plane, gain)
        if not objects:
            return TabletopResult(TableStatus.EMPTY, (), plane, "the table is empty")
        return TabletopResult(TableStatus.OK, tuple(objects), plane)

    def _rays(self, frame: RGBDFrame, rows: npt.NDArray[np.int64], cols: npt.NDArray[np.int64]
              ) -> tuple[F64, F64]:
        """Base-frame directions (scaled to unit depth) of the sampled pixels and the
        camera centre; cached, since the camera rarely moves (same result as
        transform_points(T, backproject(u, v, z)))."""
        T = np.asarray(frame.T_base_camera, dtype=np.float64)
        key = (frame.intrinsics, T.tobytes(), len(rows), len(cols), int(rows[1] - rows[0])
               if len(rows) > 1 else 1)
        if self._ray_cache is None or self._ray_cache[0] != key:
            vv, uu = np.meshgrid(rows, cols, indexing="ij")
            cam = backproject(uu, vv, np.ones(uu.size), frame.intrinsics)
            rays = (cam @ T[:3, :3].T).reshape(len(rows), len(cols), 3)
            self._ray_cache = (key, rays, T[:3, 3].copy())
        return self._ray_cache[1], self._ray_cache[2]

    # ---------------------------------------------------------------- plane
    def _fit_plane(self, pts: F64) -> Plane | None:
        cfg = self.config
        if len(pts) < 50:
            return None
        if self._last_plane is not None:  # a table does not move: keep it while it fits
            h = self._last_plane.height(pts)
            if np.count_nonzero(np.abs(h) < cfg.plane_threshold_m) > 0.5 * self._last_plane.inliers:
                return self._last_plane
        sub = pts
        if len(pts) > cfg.plane_max_points:
            sub = pts[self._rng.choice(len(pts), cfg.plane_max_points, replace=False)]
        fit = fit_plane_ransac(sub, threshold_m=cfg.plane_threshold_m,
                               iterations=cfg.plane_iterations, rng=self._rng)
        if fit is None or fit[0].inliers < 0.05 * len(sub):
            return None
        plane = fit[0]
        count = int(np.count_nonzero(np.abs(plane.height(pts)) < cfg.plane_threshold_m))
        plane = Plane(plane.normal, plane.offset, count, plane.rms_m)
        self._last_plane = plane
        return plane

    def reset(self) -> None:
        """Forget the table (call when the camera moves)."""
        self._last_plane = None

    # ---------------------------------------------------------------- clusters
    def _cluster(self, frame: RGBDFrame, pts: F64, height: F64, v_px: npt.NDArray[np.int64],
                 u_px: npt.NDArray[np.int64], plane: Plane, gain: float
                 ) -> list[ObjectMeasurement]:
        cfg = self.config
        if len(pts) < cfg.min_points:
            return []
        g = cfg.grid_m
        origin = pts[:, :2].min(axis=0)
        cells = np.floor((pts[:, :2] - origin) / g).astype(np.int64)
        shape = cells.max(axis=0) + 1
        kernel = _merge_kernel(cfg.merge_gap_cells, cfg.merge_gap_along_view_cells,
                               np.asarray(frame.T_base_camera)[:3, 2])

        def components(mask: npt.NDArray[np.bool_]) -> tuple[int, npt.NDArray[np.int32],
                                                             npt.NDArray[np.uint8]]:
            occ = np.zeros((int(shape[1]), int(shape[0])), np.uint8)
            occ[cells[mask, 1], cells[mask, 0]] = 1
            n, labels = cv2.connectedComponents(cv2.dilate(occ, kernel), connectivity=8)
            return n, np.where(mask, labels[cells[:, 1], cells[:, 0]], 0), occ

        # a lone low point is the table's depth noise, not an object: it must not
        # bridge two objects
        occ = np.zeros((int(shape[1]), int(shape[0])), np.uint8)
        occ[cells[:, 1], cells[:, 0]] = 1
        nbrs = cv2.filter2D(occ, -1, np.ones((3, 3), np.float32),
                            borderType=cv2.BORDER_CONSTANT)
        lone = (nbrs[cells[:, 1], cells[:, 0]] <= 1) & (height < cfg.lone_point_max_height_m)
        n_labels, point_label, _ = components(~lone)
        standing = np.zeros(len(pts), bool)
        for lab in range(1, n_labels):
            sel = point_label == lab
            if np.count_nonzero(sel) < cfg.min_points:
                continue
            part = _standing_part(sel, height, cfg.height_gap_m, cfg.max_floating_m)
            if not np.any(part) and _bottom_hidden(frame, pts[sel], plane):
                # seen only above something nearer (a cup behind a bin): it stands there
                part = _standing_part(sel, height, cfg.height_gap_m, np.inf)
            standing |= part
        # again without what hovers (a gripper over two cups must not join them)
        n_labels, point_label, occ = components(standing)
        # a point alone in its neighbourhood (depth noise scatters edges along the
        # viewing ray) joins its object but does not stretch its outline
        nbrs = cv2.filter2D(occ, -1, np.ones((3, 3), np.float32),
                            borderType=cv2.BORDER_CONSTANT)
        dense = nbrs[cells[:, 1], cells[:, 0]] >= cfg.min_cell_neighbours
        out: list[ObjectMeasurement] = []
        for lab in range(1, n_labels):
            sel = point_label == lab
            if np.count_nonzero(sel) < cfg.min_points:
                continue
            if np.count_nonzero(sel & dense) >= cfg.min_points:
                sel &= dense
            m = self._measure(frame, pts[sel], height[sel], v_px[sel], u_px[sel], plane, gain)
            if m is not None:
                out.append(m)
        out.sort(key=lambda o: (o.position[1], o.position[0]))
        return out

    def _measure(self, frame: RGBDFrame, pts: F64, height: F64, v_px: npt.NDArray[np.int64],
                 u_px: npt.NDArray[np.int64], plane: Plane, gain: float
                 ) -> ObjectMeasurement | None:
        cfg = self.config
        top = float(np.percentile(height, 99))
        xy = pts[:, :2].astype(np.float32)
        hull = cv2.convexHull(xy)
        hull_area = float(cv2.contourArea(hull))
        (rcx, rcy), (rw, rl), angle = cv2.minAreaRect(hull)
        (ccx, ccy), radius = cv2.minEnclosingCircle(hull)
        rect_area = max(float(rw * rl), 1e-9)
        circle_area = max(float(np.pi * radius * radius), 1e-9)
        round_score = hull_area / circle_area
        rect_score = hull_area / rect_area
        if round_score > 0.8 and round_score > rect_score:
            shape = "round"
            cx, cy, width, length = float(ccx), float(ccy), 2.0 * radius, 2.0 * radius
            yaw = 0.0
            # a circle through the hull points is less sensitive to one stray point
            fit = _fit_circle(hull.reshape(-1, 2).astype(np.float64))
            if fit is not None and abs(fit[2] - radius) < 0.15 * radius:
                cx, cy, width = fit[0], fit[1], 2.0 * fit[2]
                length = width
        else:
            shape = "rect"
            cx, cy = float(rcx), float(rcy)
            width, length = float(min(rw, rl)), float(max(rw, rl))
            yaw = float(np.radians(angle if rw >= rl else angle + 90.0))
        if not (cfg.min_width_m <= width <= cfg.max_width_m):
            return None
        if np.hypot(cx, cy) > cfg.max_reach_m:
            return None
        # hollow: the middle of the top view is empty or well below the rim
        inner = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) < 0.3 * width
        hollow = bool(np.count_nonzero(inner) < 0.02 * len(pts)
                      or float(np.median(height[inner])) < 0.7 * top)
        if top < 0.03:
            hollow = False  # flat things (plates, cloths) have no inside to see
        bottom_z = plane.z_at(cx, cy)
        # height above a tilted plane is close to vertical height for small tilts
        position = (cx, cy, bottom_z + top / 2.0)
        pixels = np.stack([v_px, u_px], axis=1).astype(np.int32)
        colour = name_colour(frame.colour[v_px, u_px], gain)
        return ObjectMeasurement(position=position, height_m=top, width_m=width,
                                 length_m=length, shape=shape, hollow=hollow, colour=colour,
                                 n_points=len(pts), yaw_rad=yaw, pixels=pixels)


def _merge_kernel(gap: int, gap_along_view: int, view_axis: F64) -> npt.NDArray[np.uint8]:
    """Dilation kernel of the top-view grid (rows y, columns x): a (2 gap + 1) square,
    stretched to +-gap_along_view cells along the camera's horizontal viewing direction."""
    r = max(gap, gap_along_view)
    k = np.zeros((2 * r + 1, 2 * r + 1), np.uint8)
    k[r - gap: r + gap + 1, r - gap: r + gap + 1] = 1
    fwd = np.asarray(view_axis[:2], dtype=np.float64)
    n = float(np.linalg.norm(fwd))
    if gap_along_view > gap and n > 0.2:  # a camera looking straight down has no such axis
        fx, fy = fwd / n
        for s in np.linspace(-gap_along_view, gap_along_view, 4 * gap_along_view + 1):
            cx, cy = int(round(r + s * fx)), int(round(r + s * fy))
            k[max(0, cy - gap): cy + gap + 1, max(0, cx - gap): cx + gap + 1] = 1
    return k


def _denoise_depth(depth_m: npt.ArrayLike, diameter_px: int, sigma_m: float
                   ) -> npt.NDArray[np.float32]:
    """An edge-preserving (bilateral) smoothing of the depth image: depth noise grows
    with z^2 (7 mm at 1.7 m in the simulated D435) and scatters an object's edges along
    the viewing ray. Only neighbours within about sigma_m in depth are averaged, so a
    container's 1-2 px rim keeps its depth (a median filter erased it) and holes (0)
    stay holes. diameter_px < 3: no smoothing."""
    d = np.asarray(depth_m, dtype=np.float32)
    if diameter_px < 3:
        return d
    d = np.where(np.isfinite(d), d, 0.0).astype(np.float32)
    return np.asarray(cv2.bilateralFilter(d, diameter_px, sigma_m, 2.0), dtype=np.float32)


def _fit_circle(xy: F64) -> tuple[float, float, float] | None:
    """Algebraic (Kasa) circle fit: (cx, cy, r), or None for fewer than 3 points."""
    if len(xy) < 3:
        return None
    x, y = xy[:, 0], xy[:, 1]
    A = np.stack([x, y, np.ones_like(x)], axis=1)
    b = x * x + y * y
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    cx, cy = sol[0] / 2.0, sol[1] / 2.0
    r2 = sol[2] + cx * cx + cy * cy
    if r2 <= 0:
        return None
    return float(cx), float(cy), float(np.sqrt(r2))


def _standing_part(sel: npt.NDArray[np.bool_], height: F64, gap_m: float, max_floating_m: float
                   ) -> npt.NDArray[np.bool_]:
    """The points of a top-view cluster that stand on the table: up to the first vertical
    gap (a gripper or a hand hovering over an object is cut off); none if it floats."""
    idx = np.nonzero(sel)[0]
    h = height[idx]
    order = np.argsort(h)
    hs = h[order]
    out = np.zeros_like(sel)
    if hs.size == 0 or hs[0] > max_floating_m:
        return out
    gaps = np.nonzero(np.diff(hs) > gap_m)[0]
    keep = order if gaps.size == 0 else order[: gaps[0] + 1]
    out[idx[keep]] = True
    return out


def _bottom_hidden(frame: RGBDFrame, pts: F64, plane: Plane, margin_m: float = 0.02,
                   min_fraction: float = 0.6) -> bool:
    """Whether the table under these points is hidden behind something nearer the camera:
    then a cluster whose lowest visible point is well above the table may still stand on
    it. A hand or a gripper hovering in the open leaves the table under it in view."""
    if len(pts) == 0:
        return False
    foot = np.array(pts, dtype=np.float64)
    nx, ny, nz = plane.normal
    foot[:, 2] = -(nx * foot[:, 0] + ny * foot[:, 1] + plane.offset) / nz
    T = np.asarray(frame.T_base_camera, dtype=np.float64)
    cam = (foot - T[:3, 3]) @ T[:3, :3]
    k = frame.intrinsics
    z = cam[:, 2]
    ok = z > 0.05
    u = np.round(k.fx * cam[ok, 0] / z[ok] + k.cx).astype(np.int64)
    v = np.round(k.fy * cam[ok, 1] / z[ok] + k.cy).astype(np.int64)
    inside = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    if not np.any(inside):
        return False
    seen = np.asarray(frame.depth_m)[v[inside], u[inside]]
    valid = np.isfinite(seen) & (seen > 0.05)
    if np.count_nonzero(valid) < 0.5 * len(seen):
        return False
    nearer = seen[valid] < z[ok][inside][valid] - margin_m
    return bool(np.mean(nearer) >= min_fraction)


def _capsule_distance(points: F64, p0: Sequence[float], p1: Sequence[float]) -> F64:
    a = np.asarray(p0, dtype=np.float64)
    ab = np.asarray(p1, dtype=np.float64) - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.asarray(np.linalg.norm(points - (a + t[:, None] * ab), axis=1), dtype=np.float64)
