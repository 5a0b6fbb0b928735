"""Sensors: RGB-D cameras (simulated, recorded, Intel RealSense), microphones, calibration.

Every camera implements ``Camera`` (connect, read an ``RGBDFrame``, disconnect); every
microphone yields ``AudioChunk`` at the sample rate speech wants. Hardware packages are
optional: a missing one raises ``MissingExtraError`` with the pip line.
"""

from nmm_hri.sensors.camera import (
    CAMERAS,
    Camera,
    CameraError,
    EndOfStream,
    FrameListCamera,
    SimCamera,
    make_camera,
)

__all__ = ["CAMERAS", "Camera", "CameraError", "EndOfStream", "FrameListCamera", "SimCamera",
           "make_camera"]
