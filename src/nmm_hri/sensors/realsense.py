"""Intel RealSense D4xx over pyrealsense2 (optional extra ``hardware``).

Colour (RGB8) and depth (Z16) are streamed at the same resolution; depth is aligned to
colour (``rs.align``) and then filtered (spatial, temporal, hole filling; chosen by name,
run between a depth->disparity and a disparity->depth transform as Intel recommends).
Intrinsics come from the device's colour stream profile, the depth scale from the depth
sensor; the frame time is the colour frame's device timestamp, in seconds from the first
frame (or absolute with ``absolute_time``). ``record_to`` writes a .bag while streaming;
``play_from`` replays a .bag instead of a device (``real_time=False`` reads as fast as the
reader asks and ends with EndOfStream).

The vendor module is injected (``rs=``) so tests run against a fake pipeline.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError
from nmm_hri.messages import CameraIntrinsics, RGBDFrame
from nmm_hri.sensors.camera import Camera, CameraError, EndOfStream

DEPTH_FILTERS = ("spatial", "temporal", "hole_filling")


def load_pyrealsense2() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise MissingExtraError("pyrealsense2", "hardware") from None
    except OSError as exc:  # libusb missing
        raise CameraError(f"pyrealsense2 could not load a system library ({exc}): "
                          "sudo apt-get install libusb-1.0-0") from None
    return rs


@dataclass(frozen=True)
class RealSenseConfig:
    """serial: pick one camera (None: the first). width/height/fps for both streams.
    filters: names from DEPTH_FILTERS, applied in that order. T_base_camera: (4, 4) from
    `nmm-hri calibrate` (row-major nested tuples); None: identity (uncalibrated)."""

    serial: str | None = None
    width: int = 640
    height: int = 480
    fps: int = 30
    filters: tuple[str, ...] = ("spatial", "temporal")
    record_to: str | None = None
    play_from: str | None = None
    real_time: bool = False
    absolute_time: bool = False
    timeout_s: float = 5.0
    T_base_camera: tuple[tuple[float, ...], ...] | None = None


def list_realsense_devices(rs: Any | None = None) -> list[dict[str, str]]:
    """Connected RealSense devices: name, serial, firmware, usb type."""
    rs = rs or load_pyrealsense2()
    out = []
    for dev in rs.context().query_devices():
        def info(key: str, dev: Any = dev) -> str:
            field = getattr(rs.camera_info, key)
            return str(dev.get_info(field)) if dev.supports(field) else ""
        out.append({"name": info("name"), "serial": info("serial_number"),
                    "firmware": info("firmware_version"), "usb": info("usb_type_descriptor")})
    return out


class RealSenseCamera(Camera):
    """A RealSense D435(i)/D455 (or a .bag recording of one)."""

    name = "realsense"

    def __init__(self, config: RealSenseConfig | None = None, *, rs: Any | None = None) -> None:
        super().__init__()
        self.config = config or RealSenseConfig()
        self._rs: Any = rs
        self._pipeline: Any = None
        self._align: Any = None
        self._filters: list[Any] = []
        self._intrinsics: CameraIntrinsics | None = None
        self.distortion: tuple[float, ...] = ()
        self.depth_scale_m = 0.001
        self._t0_ms: float | None = None
        self.frames_read = 0
        T = np.eye(4) if self.config.T_base_camera is None else np.asarray(
            self.config.T_base_camera, dtype=float)
        if T.shape != (4, 4):
            raise CameraError(f"T_base_camera must be 4x4, got {T.shape}")
        self.T_base_camera: npt.NDArray[np.float64] = T
        self.calibrated = self.config.T_base_camera is not None

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        if self.connected:
            return
        rs = self._rs = self._rs or load_pyrealsense2()
        c = self.config
        unknown = [f for f in c.filters if f not in DEPTH_FILTERS]
        if unknown:
            raise CameraError(f"unknown depth filters {unknown}; filters are: "
                              f"{', '.join(DEPTH_FILTERS)}")
        if c.play_from and c.record_to:
            raise CameraError("a camera can play from a .bag or record to one, not both")
        cfg = rs.config()
        if c.play_from:
            if not Path(c.play_from).exists():
                raise CameraError(f"no recording at {c.play_from}")
            cfg.enable_device_from_file(str(c.play_from), repeat_playback=False)
        else:
            if c.serial:
                cfg.enable_device(c.serial)
            cfg.enable_stream(rs.stream.depth, c.width, c.height, rs.format.z16, c.fps)
            cfg.enable_stream(rs.stream.color, c.width, c.height, rs.format.rgb8, c.fps)
            if c.record_to:
                Path(c.record_to).parent.mkdir(parents=True, exist_ok=True)
                cfg.enable_record_to_file(str(c.record_to))
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(cfg)
        except RuntimeError as exc:
            which = f"serial {c.serial}" if c.serial else "any"
            raise CameraError(
                f"could not start the RealSense camera ({which}): {exc}. Is it plugged into a "
                "USB 3 port and not used by another program? `nmm-hri doctor` lists cameras"
            ) from None
        self._pipeline = pipeline
        device = profile.get_device()
        if c.play_from:
            device.as_playback().set_real_time(c.real_time)
        self.depth_scale_m = float(device.first_depth_sensor().get_depth_scale())
        video = profile.get_stream(rs.stream.color).as_video_stream_profile()
        intr = video.get_intrinsics()
        self._intrinsics = CameraIntrinsics(int(intr.width), int(intr.height), float(intr.fx),
                                            float(intr.fy), float(intr.ppx), float(intr.ppy))
        self.distortion = tuple(float(v) for v in intr.coeffs)
        self._align = rs.align(rs.stream.color)
        self._filters = self._make_filters(rs, c.filters)
        self._t0_ms = None
        super().connect()

    @staticmethod
    def _make_filters(rs: Any, names: tuple[str, ...]) -> list[Any]:
        made = {"spatial": rs.spatial_filter, "temporal": rs.temporal_filter,
                "hole_filling": rs.hole_filling_filter}
        in_disparity = [made[n]() for n in names if n in ("spatial", "temporal")]
        after = [made[n]() for n in names if n not in ("spatial", "temporal")]
        if in_disparity:
            in_disparity = [rs.disparity_transform(True), *in_disparity,
                            rs.disparity_transform(False)]
        return in_disparity + after

    def disconnect(self) -> None:
        if self._pipeline is not None:
            with contextlib.suppress(RuntimeError):
                self._pipeline.stop()
            self._pipeline = None
        super().disconnect()

    # ------------------------------------------------------------------ frames
    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise CameraError("intrinsics are read from the device: connect() first")
        return self._intrinsics

    def read(self, timeout_s: float | None = None) -> RGBDFrame:
        self._need_connection()
        rs = self._rs
        timeout_ms = round(1000 * (timeout_s or self.config.timeout_s))
        try:
            frames = self._pipeline.wait_for_frames(timeout_ms)
        except RuntimeError as exc:
            if self.config.play_from:
                raise EndOfStream(f"{self.config.play_from}: end of recording after "
                                  f"{self.frames_read} frames") from None
            raise CameraError(f"the RealSense camera stopped delivering frames: {exc}") from None
        aligned = self._align.process(frames)
        depth = aligned.get_depth_frame()
        colour = aligned.get_color_frame()
        if not depth or not colour:
            raise CameraError("the RealSense camera sent a frame set without depth or colour")
        for f in self._filters:
            depth = f.process(depth)
        depth_raw = np.asanyarray(depth.get_data())
        depth_m = (depth_raw.astype(np.float32) * np.float32(self.depth_scale_m))
        rgb = np.asanyarray(colour.get_data())
        fmt = colour.get_profile().format()
        if fmt == rs.format.bgr8:
            rgb = rgb[:, :, ::-1]
        elif fmt != rs.format.rgb8:
            raise CameraError(f"colour format {fmt} is not supported (use rgb8 or bgr8)")
        ts_ms = float(colour.get_timestamp())
        if self._t0_ms is None:
            self._t0_ms = ts_ms
        t = ts_ms / 1000.0 if self.config.absolute_time else (ts_ms - self._t0_ms) / 1000.0
        self.frames_read += 1
        intr = self.intrinsics
        if rgb.shape[:2] != (intr.height, intr.width):
            raise CameraError(f"colour is {rgb.shape[:2]}, intrinsics say "
                              f"{(intr.height, intr.width)}")
        return RGBDFrame(rgb, depth_m, intr, self.T_base_camera, t)


__all__ = ["DEPTH_FILTERS", "RealSenseCamera", "RealSenseConfig", "list_realsense_devices",
           "load_pyrealsense2"]
