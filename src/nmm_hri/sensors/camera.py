"""The camera interface and the cameras that need no hardware.

A camera has a short lifecycle (connect, read, disconnect) and is a context manager. read()
returns one ``RGBDFrame``: colour (H, W, 3) uint8 RGB, depth_m (H, W) float32 metres
aligned to the colour image (0 = no depth), the colour stream's intrinsics, the
camera-to-base transform ``T_base_camera`` and the session time t in seconds.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.device import Device
from nmm_hri.errors import NmmHriError
from nmm_hri.messages import CameraIntrinsics, RGBDFrame


class CameraError(NmmHriError):
    """A camera is missing, busy, or stopped delivering frames."""


class EndOfStream(CameraError):
    """A recorded stream (a .bag file, a frame list) has no more frames."""


class Camera(Device, abc.ABC):
    """connect, read frames, disconnect. Use as a context manager."""

    name: str = "camera"


    def _need_connection(self) -> None:
        if not self._connected:
            raise CameraError(f"{type(self).__name__}.read() needs connect() first "
                              "(or use the camera as a context manager)")

    @property
    @abc.abstractmethod
    def intrinsics(self) -> CameraIntrinsics:
        """The colour stream's pinhole intrinsics (depth is aligned to it)."""

    @abc.abstractmethod
    def read(self, timeout_s: float = 1.0) -> RGBDFrame:
        """The next aligned frame; raises CameraError (EndOfStream for recordings)."""

    def frames(self, limit: int | None = None) -> Iterator[RGBDFrame]:
        """Frames until the stream ends (or `limit` frames)."""
        n = 0
        while limit is None or n < limit:
            try:
                yield self.read()
            except EndOfStream:
                return
            n += 1


class SimCamera(Camera):
    """The MuJoCo scene's RGB-D camera (``SimWorld.render_rgbd``); time is the physics clock.

    advance_s: physics time stepped before each frame (0: render the world as it is)."""

    name = "sim"

    def __init__(self, world: Any, *, noise: bool | None = None, advance_s: float = 0.0
                 ) -> None:
        super().__init__()
        self.world = world
        self.noise = noise
        self.advance_s = advance_s

    @property
    def intrinsics(self) -> CameraIntrinsics:
        intr: CameraIntrinsics = self.world.camera_intrinsics()
        return intr

    @property
    def T_base_camera(self) -> npt.NDArray[np.float64]:
        return np.asarray(self.world.T_base_camera(), dtype=float)

    def read(self, timeout_s: float = 1.0) -> RGBDFrame:
        self._need_connection()
        if self.advance_s > 0:
            self.world.advance(self.advance_s)
        frame: RGBDFrame = self.world.render_rgbd(noise=self.noise)
        return frame


class FrameListCamera(Camera):
    """Frames given in advance (a recorded session, a test); EndOfStream after the last."""

    name = "frames"

    def __init__(self, frames: Sequence[RGBDFrame]) -> None:
        super().__init__()
        if not frames:
            raise CameraError("FrameListCamera needs at least one frame")
        self._frames = list(frames)
        self._i = 0

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._frames[0].intrinsics

    def read(self, timeout_s: float = 1.0) -> RGBDFrame:
        self._need_connection()
        if self._i >= len(self._frames):
            raise EndOfStream(f"no more frames after {len(self._frames)}")
        frame = self._frames[self._i]
        self._i += 1
        return frame


def _realsense(**kwargs: Any) -> Camera:
    from nmm_hri.sensors.realsense import RealSenseCamera, RealSenseConfig

    return RealSenseCamera(RealSenseConfig(**kwargs))


CAMERAS: dict[str, Callable[..., Camera]] = {
    "sim": SimCamera,
    "frames": FrameListCamera,
    "realsense": _realsense,
}


def make_camera(kind: str, **kwargs: Any) -> Camera:
    try:
        factory = CAMERAS[kind]
    except KeyError:
        raise CameraError(f"no camera kind {kind!r}; kinds are: {', '.join(sorted(CAMERAS))}"
                          ) from None
    return factory(**kwargs)
