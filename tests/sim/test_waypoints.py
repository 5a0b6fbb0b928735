"""Straight tool paths: the lazily made waypoints are the slerp interpolation, bit for bit."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np

from nmm_hri.robot.kinematics import (
    CART_STEP_M,
    CART_STEP_RAD,
    Q_HOME,
    cartesian_waypoints,
    fk_tool,
    rotation_angle,
    slerp_rotation,
)


def _by_slerp(T0: np.ndarray, poses: list[np.ndarray]) -> list[np.ndarray]:
    out, prev = [T0], T0
    for T in poses:
        dist = float(np.linalg.norm(T[:3, 3] - prev[:3, 3]))
        n = max(1, math.ceil(max(dist / CART_STEP_M,
                                 rotation_angle(prev[:3, :3], T[:3, :3]) / CART_STEP_RAD)))
        for k in range(1, n + 1):
            W = np.eye(4)
            W[:3, 3] = (1 - k / n) * prev[:3, 3] + k / n * T[:3, 3]
            W[:3, :3] = slerp_rotation(prev[:3, :3], T[:3, :3], k / n)
            out.append(W)
        prev = T
    return out


def test_waypoints_are_the_slerp_path_exactly() -> None:
    rng = np.random.default_rng(3)
    for _ in range(40):
        q0 = np.array(Q_HOME) + rng.normal(0.0, 0.4, 6)
        T0 = fk_tool(q0)
        poses = [fk_tool(q0 + rng.normal(0.0, 0.3, 6)) for _ in range(2)]
        poses.append(poses[-1].copy())  # a segment that does not move
        got = cartesian_waypoints(T0, poses)
        want = _by_slerp(T0, poses)
        assert len(got) == len(want)
        assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
        # every step stays within the interpolation limits
        for a, b in pairwise(got):
            assert np.linalg.norm(b[:3, 3] - a[:3, 3]) <= CART_STEP_M + 1e-12
            assert rotation_angle(a[:3, :3], b[:3, :3]) <= CART_STEP_RAD + 1e-9
