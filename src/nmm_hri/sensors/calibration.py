"""The camera-to-base transform ``T_base_camera`` from a ChArUco board.

Two ways (OpenCV's aruco module, extra ``vision``):

- ``table``: the board lies on the table at a pose measured in the base frame (e.g. its
  origin corner touched with the TCP): ``T_base_camera = T_base_board @ inv(T_camera_board)``.
- ``gripper``: the board is held in the gripper and shown in several poses; each sample
  pairs the arm's ``T_base_tool`` with the detected ``T_camera_board``; OpenCV's hand-eye
  solver (eye-to-hand form) gives ``T_base_camera``.

The result is saved as JSON (``save_calibration``) with the reprojection error and the
board, and read back by ``load_calibration`` (e.g. ``RealSenseConfig(T_base_camera=...)``).
The command that drives a camera and an arm through it is ``nmm-hri calibrate``
(nmm_hri/calibrate.py): this module knows no robot and no simulator.
Frames: the camera optical frame is x right, y down, z forward; the board frame is
OpenCV's: origin at the top-left corner of the printed board, x along its rows, y down its
columns, z into the board (a board lying face up on the table has z pointing down).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError, NmmHriError
from nmm_hri.messages import CameraIntrinsics

Mat4 = npt.NDArray[np.float64]
DEFAULT_PATH = Path("~/.config/nmm-hri/calibration.json")


class CalibrationError(NmmHriError):
    """The board was not seen well enough, or the samples do not determine a transform."""


def opencv() -> Any:
    try:
        import cv2
    except ImportError:
        raise MissingExtraError("opencv-contrib-python", "vision") from None
    if not hasattr(cv2, "aruco"):
        raise MissingExtraError("opencv-contrib-python", "vision")
    return cv2


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: squares_x by squares_y chessboard squares of square_m metres with
    ArUco markers of marker_m metres from the named OpenCV dictionary."""

    squares_x: int = 5
    squares_y: int = 7
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def board(self) -> Any:
        cv2 = opencv()
        try:
            d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        except AttributeError:
            raise CalibrationError(f"no ArUco dictionary {self.dictionary!r}") from None
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m,
                                      self.marker_m, d)

    def image(self, pixels_per_square: int = 100, margin_px: int = 20) -> npt.NDArray[np.uint8]:
        """The board to print (greyscale)."""
        size = (self.squares_x * pixels_per_square, self.squares_y * pixels_per_square)
        img: npt.NDArray[np.uint8] = self.board().generateImage(size, marginSize=margin_px)
        return img


def camera_matrix(intr: CameraIntrinsics) -> npt.NDArray[np.float64]:
    return np.array([[intr.fx, 0.0, intr.cx], [0.0, intr.fy, intr.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class BoardPose:
    T_camera_board: Mat4
    corners: int
    reprojection_px: float


def detect_board(image_rgb: npt.ArrayLike, intr: CameraIntrinsics, spec: BoardSpec,
                 distortion: Sequence[float] = (), min_corners: int = 6) -> BoardPose:
    """The board's pose in the camera frame from one colour image."""
    cv2 = opencv()
    img = np.asarray(image_rgb)
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    n = 0 if ids is None else len(ids)
    if n < min_corners:
        raise CalibrationError(f"saw {n} ChArUco corners, need {min_corners}: show the whole "
                               "board, well lit, not at a grazing angle")
    obj, pts = board.matchImagePoints(corners, ids)
    K = camera_matrix(intr)
    dist = np.asarray(distortion if len(distortion) else np.zeros(5), dtype=float)
    ok, rvec, tvec = cv2.solvePnP(obj, pts, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationError("solvePnP failed on the detected corners")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pts.reshape(-1, 2)) ** 2, 1))))
    T = np.eye(4)
    T[:3, :3], _ = cv2.Rodrigues(rvec)
    T[:3, 3] = tvec.ravel()
    return BoardPose(T, n, err)


def _inv(T: Mat4) -> Mat4:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def board_on_table_pose(x: float, y: float, z: float = 0.0, yaw_rad: float = 0.0) -> Mat4:
    """T_base_board for a board lying face up on the table, its origin (the printed
    top-left corner) at (x, y, z); yaw turns its x axis from the base x axis about z.
    Face up: the board's z axis points down into the table."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    R_yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T[:3, :3] = R_yaw @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x, y, z)
    return T


def calibrate_from_table(T_camera_board: Mat4, T_base_board: Mat4) -> Mat4:
    return np.asarray(T_base_board, float) @ _inv(np.asarray(T_camera_board, float))


def calibrate_eye_to_hand(T_base_tool: Sequence[Mat4], T_camera_board: Sequence[Mat4]) -> Mat4:
    """T_base_camera from samples of a board held in the gripper (at least 3 poses with
    different orientations; more and more varied is better)."""
    cv2 = opencv()
    if len(T_base_tool) != len(T_camera_board) or len(T_base_tool) < 3:
        raise CalibrationError(f"need at least 3 paired samples, got {len(T_base_tool)} arm "
                               f"poses and {len(T_camera_board)} board poses")
    # eye-to-hand: feed the inverse arm poses (base in the tool frame) to calibrateHandEye
    inv = [_inv(np.asarray(T, float)) for T in T_base_tool]
    R_cam, t_cam = cv2.calibrateHandEye(
        [T[:3, :3] for T in inv], [T[:3, 3] for T in inv],
        [np.asarray(T, float)[:3, :3] for T in T_camera_board],
        [np.asarray(T, float)[:3, 3] for T in T_camera_board], method=cv2.CALIB_HAND_EYE_PARK)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R_cam, np.asarray(t_cam).ravel()
    if not np.all(np.isfinite(T)):
        raise CalibrationError("the samples do not determine the transform: vary the "
                               "board's orientation more")
    return T


def save_calibration(path: str | Path, T_base_camera: Mat4, **info: Any) -> Path:
    p = Path(path).expanduser()
    p.parent.mkdir(parents=True, exist_ok=True)
    data = {"T_base_camera": np.asarray(T_base_camera, float).tolist(),
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S"), **info}
    p.write_text(json.dumps(data, indent=2, default=str))
    return p


def load_calibration(path: str | Path = DEFAULT_PATH) -> Mat4:
    p = Path(path).expanduser()
    try:
        T = np.asarray(json.loads(p.read_text())["T_base_camera"], dtype=float)
    except (OSError, ValueError, KeyError) as exc:
        raise CalibrationError(f"cannot read a calibration from {p}: {exc}; run "
                               "`nmm-hri calibrate`") from None
    if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise CalibrationError(f"{p}: T_base_camera is not a 4x4 rigid transform")
    return T
