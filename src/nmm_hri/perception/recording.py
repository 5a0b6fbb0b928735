"""Recorded RGB-D frames, compressed for session files.

Colour is a JPEG, depth a 16-bit PNG in millimetres (0 = no depth; lossless to 1 mm,
the D435i's own depth unit), both base64 text so a session stays one JSON file. A
640x480 frame takes about 60-90 kB (JPEG quality 90 plus the PNG), against 2.1 MB raw.

    record = encode_frame(frame, robot_q=q)      # a dict: the session's `frames` entry
    frame, q = decode_frame(record)
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from nmm_hri.messages import CameraIntrinsics, RGBDFrame
from nmm_hri.perception.errors import PerceptionError

MAX_DEPTH_M = 65.535  # the largest depth a 16-bit millimetre PNG holds


@dataclass(frozen=True)
class RecordedFrame:
    """A decoded session frame: the RGB-D frame and the robot's joint angles then."""

    frame: RGBDFrame
    robot_q: tuple[float, ...] | None = None


def encode_frame(frame: RGBDFrame, *, robot_q: Sequence[float] | None = None,
                 jpeg_quality: int = 90) -> dict[str, Any]:
    """One frame as a JSON-able dict (the session format's `frames` entry)."""
    bgr = cv2.cvtColor(np.asarray(frame.colour), cv2.COLOR_RGB2BGR)
    ok, jpg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    depth = np.asarray(frame.depth_m, dtype=np.float64)
    mm = np.where(np.isfinite(depth) & (depth > 0), np.round(depth * 1000.0), 0.0)
    mm = np.clip(mm, 0, 65535).astype(np.uint16)
    ok2, png = cv2.imencode(".png", mm, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not (ok and ok2):  # pragma: no cover - OpenCV always encodes these
        raise PerceptionError("could not compress the frame")
    k = frame.intrinsics
    out: dict[str, Any] = {
        "t": float(frame.t),
        "colour_jpeg": base64.b64encode(jpg.tobytes()).decode("ascii"),
        "depth_png_mm": base64.b64encode(png.tobytes()).decode("ascii"),
        "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy,
                       "cx": k.cx, "cy": k.cy},
        "T_base_camera": [[float(v) for v in row] for row in np.asarray(frame.T_base_camera)],
    }
    if robot_q is not None:
        out["robot_q"] = [float(v) for v in robot_q]
    return out


def _b64(text: str, what: str) -> npt.NDArray[np.uint8]:
    try:
        return np.frombuffer(base64.b64decode(text, validate=True), dtype=np.uint8)
    except (ValueError, TypeError) as exc:
        raise PerceptionError(f"{what}: not base64 text ({exc})") from None


def decode_frame(record: Mapping[str, Any] | Any) -> RecordedFrame:
    """A session `frames` entry (a dict, or the session model's FrameModel) back to an
    RGBDFrame; raises PerceptionError naming what is wrong."""
    rec = record if isinstance(record, Mapping) else record.model_dump()
    jpg = _b64(rec["colour_jpeg"], "colour_jpeg")
    png = _b64(rec["depth_png_mm"], "depth_png_mm")
    bgr = cv2.imdecode(jpg, cv2.IMREAD_COLOR)
    mm = cv2.imdecode(png, cv2.IMREAD_UNCHANGED)
    if bgr is None:
        raise PerceptionError("colour_jpeg: not a JPEG image")
    if mm is None or mm.dtype != np.uint16 or mm.ndim != 2:
        raise PerceptionError("depth_png_mm: not a single-channel 16-bit PNG")
    k = rec["intrinsics"]
    intr = CameraIntrinsics(int(k["width"]), int(k["height"]), float(k["fx"]), float(k["fy"]),
                            float(k["cx"]), float(k["cy"]))
    if bgr.shape[:2] != (intr.height, intr.width) or mm.shape != (intr.height, intr.width):
        raise PerceptionError(
            f"frame images are {bgr.shape[1]}x{bgr.shape[0]} (colour) and "
            f"{mm.shape[1]}x{mm.shape[0]} (depth), intrinsics say {intr.width}x{intr.height}")
    frame = RGBDFrame(colour=np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), np.uint8),
                      depth_m=(mm.astype(np.float32) / np.float32(1000.0)),
                      intrinsics=intr, T_base_camera=np.asarray(rec["T_base_camera"], float),
                      t=float(rec["t"]))
    q = rec.get("robot_q")
    return RecordedFrame(frame, tuple(float(v) for v in q) if q is not None else None)
