"""ChArUco calibration on a synthetic image of a board at a known pose, and hand-eye."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from nmm_hri.messages import CameraIntrinsics  # noqa: E402
from nmm_hri.robot.ur_rtde import rotvec_to_matrix  # noqa: E402
from nmm_hri.sensors.calibration import (  # noqa: E402
    BoardSpec,
    CalibrationError,
    board_on_table_pose,
    calibrate_eye_to_hand,
    calibrate_from_table,
    camera_matrix,
    detect_board,
    load_calibration,
    save_calibration,
)

INTR = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)


def _render(spec: BoardSpec, T_camera_board: np.ndarray) -> np.ndarray:
    """The printed board seen by a pinhole camera (a homography of the board image)."""
    ppm = 2500  # pixels per metre of the board image
    margin = 20
    img = spec.board().generateImage((round(spec.squares_x * spec.square_m * ppm) + 2 * margin,
                                      round(spec.squares_y * spec.square_m * ppm) + 2 * margin),
                                     marginSize=margin)
    # board image pixel (u, v) -> board point (x, y, 0): x = (u - margin) / ppm
    S = np.array([[1 / ppm, 0, -margin / ppm], [0, 1 / ppm, -margin / ppm], [0, 0, 1]])
    K = camera_matrix(INTR)
    H = K @ np.column_stack([T_camera_board[:3, 0], T_camera_board[:3, 1],
                             T_camera_board[:3, 3]]) @ S
    out = cv2.warpPerspective(img, H, (INTR.width, INTR.height), borderValue=128)
    return np.stack([out] * 3, axis=-1)


def test_table_calibration_recovers_the_camera_pose(tmp_path: Path) -> None:
    spec = BoardSpec()
    T_cb = np.eye(4)
    T_cb[:3, :3] = rotvec_to_matrix([math.radians(20), 0.0, math.radians(10)])
    T_cb[:3, 3] = [-0.1, -0.14, 0.7]
    pose = detect_board(_render(spec, T_cb), INTR, spec)
    assert pose.corners >= 20 and pose.reprojection_px < 0.5
    np.testing.assert_allclose(pose.T_camera_board[:3, 3], T_cb[:3, 3], atol=3e-3)
    T_base_board = board_on_table_pose(0.3, -0.1, 0.0, math.radians(30))
    T = calibrate_from_table(pose.T_camera_board, T_base_board)
    truth = T_base_board @ np.linalg.inv(T_cb)
    np.testing.assert_allclose(T, truth, atol=5e-3)
    path = save_calibration(tmp_path / "cal.json", T, method="table")
    np.testing.assert_allclose(load_calibration(path), T)


def test_a_blank_image_says_what_to_do() -> None:
    with pytest.raises(CalibrationError, match="show the whole board"):
        detect_board(np.full((480, 640, 3), 128, np.uint8), INTR, BoardSpec())


def test_eye_to_hand_recovers_the_camera_from_arm_and_board_poses() -> None:
    rng = np.random.default_rng(3)
    T_base_camera = np.eye(4)
    T_base_camera[:3, :3] = rotvec_to_matrix([2.0, -0.5, 0.3])
    T_base_camera[:3, 3] = [0.9, -0.4, 0.6]
    T_tool_board = np.eye(4)
    T_tool_board[:3, 3] = [0.0, 0.02, 0.05]
    arm, board = [], []
    for _ in range(8):
        T = np.eye(4)
        T[:3, :3] = rotvec_to_matrix(rng.normal(scale=0.6, size=3))
        T[:3, 3] = rng.uniform([0.2, -0.2, 0.2], [0.4, 0.2, 0.4])
        arm.append(T)
        board.append(np.linalg.inv(T_base_camera) @ T @ T_tool_board)
    np.testing.assert_allclose(calibrate_eye_to_hand(arm, board), T_base_camera, atol=1e-6)
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate_eye_to_hand(arm[:2], board[:2])


def test_missing_file_names_the_command(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="nmm-hri calibrate"):
        load_calibration(tmp_path / "none.json")
