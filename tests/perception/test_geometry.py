"""Geometry on synthetic frames with known answers: plane fit, lifting, Eq. 1."""

from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.perception.geometry import (
    backproject,
    depth_at,
    fit_plane_ransac,
    point_line_distance,
    project_points,
    transform_points,
)
from nmm_hri.perception.synthetic import Primitive, default_intrinsics, look_at, render_synthetic


def test_plane_fit_recovers_a_tilted_plane_among_outliers() -> None:
    rng = np.random.default_rng(1)
    n_true = np.array([0.05, -0.03, 1.0])
    n_true /= np.linalg.norm(n_true)
    xy = rng.uniform(-0.5, 0.5, (3000, 2))
    z = -(n_true[0] * xy[:, 0] + n_true[1] * xy[:, 1] - 0.02) / n_true[2]
    pts = np.column_stack([xy, z + rng.normal(0, 0.001, len(xy))])
    outliers = rng.uniform(-0.5, 0.5, (1500, 3))
    fit = fit_plane_ransac(np.vstack([pts, outliers]), threshold_m=0.004, rng=rng)
    assert fit is not None
    plane, mask = fit
    assert np.degrees(np.arccos(np.dot(plane.normal, n_true))) < 0.5
    assert abs(plane.offset + 0.02 / 1.0) < 0.003
    assert mask[:3000].mean() > 0.95


def test_plane_fit_refuses_a_wall() -> None:
    rng = np.random.default_rng(2)
    yz = rng.uniform(-0.5, 0.5, (2000, 2))
    wall = np.column_stack([np.full(len(yz), 0.3), yz])
    assert fit_plane_ransac(wall, rng=rng) is None


def test_backproject_inverts_project() -> None:
    K = default_intrinsics()
    T = look_at((0.0, -1.0, 0.8), (0.4, 0.0, 0.0))
    pts = np.array([[0.3, 0.1, 0.0], [0.5, -0.2, 0.1], [0.2, 0.3, 0.05]])
    uv, z = project_points(pts, K, T)
    back = transform_points(T, backproject(uv[:, 0], uv[:, 1], z, K))
    np.testing.assert_allclose(back, pts, atol=1e-9)


def test_depth_at_ignores_holes() -> None:
    depth = np.full((20, 20), 1.5, np.float32)
    depth[8:12, 8:12] = 0.0  # a hole under the keypoint
    depth[10, 13] = np.nan
    assert depth_at(depth, 10, 10, radius_px=3) == pytest.approx(1.5)
    assert depth_at(np.zeros((20, 20), np.float32), 10, 10) is None
    assert depth_at(depth, 50, 10) is None


def test_point_line_distance_is_eq1() -> None:
    d = point_line_distance([[1.0, 1.0, 0.0], [0.0, 0.0, 2.0]], [0, 0, 0], [2.0, 0.0, 0.0])
    np.testing.assert_allclose(d, [1.0, 2.0])


def test_synthetic_depth_matches_geometry() -> None:
    frame = render_synthetic([Primitive("box", 0.3, 0.0, 0.1, 0.05, 0.05)])
    K = frame.intrinsics
    uv, z = project_points([[0.3, 0.0, 0.1]], K, frame.T_base_camera)  # top face centre
    assert depth_at(frame.depth_m, uv[0, 0], uv[0, 1], 1) == pytest.approx(z[0], abs=2e-3)
