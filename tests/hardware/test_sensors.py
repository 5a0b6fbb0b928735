"""The Camera contract over the simulated camera, a frame list and the RealSense driver on a
faked pyrealsense2; the microphone on a faked sounddevice; resampling."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from nmm_hri.messages import RGBDFrame
from nmm_hri.sensors import Camera, CameraError, EndOfStream, FrameListCamera, make_camera
from nmm_hri.sensors.microphone import (
    Microphone,
    MicrophoneConfig,
    MicrophoneError,
    list_microphones,
    resample,
)
from nmm_hri.sensors.realsense import RealSenseCamera, RealSenseConfig, list_realsense_devices

from .fakes import FakeRealSense, FakeSoundDevice


def _sim_camera() -> Camera:
    pytest.importorskip("mujoco")
    from nmm_hri.sensors import SimCamera
    from nmm_hri.sim.world import SimWorld

    return SimCamera(SimWorld("default"), advance_s=0.05)


def _frames() -> Camera:
    rs = RealSenseCamera(rs=FakeRealSense())
    with rs:
        frames = [rs.read() for _ in range(3)]
    return FrameListCamera(frames)


@pytest.fixture(params=["sim", "realsense-fake", "frames"])
def camera(request: pytest.FixtureRequest) -> Iterator[Camera]:
    cam = {"sim": _sim_camera, "realsense-fake": lambda: RealSenseCamera(rs=FakeRealSense()),
           "frames": _frames}[request.param]()
    yield cam
    cam.disconnect()


def test_read_needs_connect(camera: Camera) -> None:
    with pytest.raises(CameraError, match="connect"):
        camera.read()


def test_frames_match_the_intrinsics_and_units(camera: Camera) -> None:
    with camera:
        a, b = camera.read(), camera.read()
        intr = camera.intrinsics
    for f in (a, b):
        assert isinstance(f, RGBDFrame)
        assert f.colour.shape == (intr.height, intr.width, 3) and f.colour.dtype == np.uint8
        assert f.depth_m.shape == (intr.height, intr.width) and f.depth_m.dtype == np.float32
        valid = f.depth_m[f.depth_m > 0]
        assert valid.size > 0 and 0.1 < float(np.median(valid)) < 10.0  # metres, not mm
        assert f.T_base_camera.shape == (4, 4)
        assert not f.depth_m.flags.writeable
    assert b.t > a.t >= 0.0
    assert 0 < intr.cx < intr.width and intr.fx > 0


def test_realsense_aligns_filters_and_times_frames() -> None:
    fake = FakeRealSense()
    cam = RealSenseCamera(RealSenseConfig(filters=("spatial", "temporal", "hole_filling")),
                          rs=fake)
    with cam:
        f0, f1 = cam.read(), cam.read()
    assert fake.filters_run[:5] == ["disparity", "spatial", "temporal", "disparity",
                                    "hole_filling"]
    assert f1.t - f0.t == pytest.approx(1 / 30, abs=1e-6)
    assert f0.depth_m[0, 0] == pytest.approx(0.8)
    streams = fake.started[0].streams
    assert streams[0][0] == "stream.depth" and streams[1][3] == "format.rgb8"


def test_realsense_records_and_plays_back(tmp_path: Path) -> None:
    bag = tmp_path / "session.bag"
    with RealSenseCamera(RealSenseConfig(record_to=str(bag)), rs=FakeRealSense()) as cam:
        live = [cam.read() for _ in range(4)]
    with RealSenseCamera(RealSenseConfig(play_from=str(bag)), rs=FakeRealSense()) as cam:
        played = list(cam.frames())
    assert len(played) == 4
    for a, b in zip(live, played, strict=True):
        np.testing.assert_array_equal(a.colour, b.colour)
        np.testing.assert_array_equal(a.depth_m, b.depth_m)
        assert a.t == b.t


def test_realsense_errors_say_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="USB 3"):
        RealSenseCamera(rs=FakeRealSense(devices=0)).connect()
    with pytest.raises(CameraError, match="busy"):
        RealSenseCamera(rs=FakeRealSense(busy=True)).connect()
    with pytest.raises(CameraError, match="no recording"):
        RealSenseCamera(RealSenseConfig(play_from=str(tmp_path / "x.bag")),
                        rs=FakeRealSense()).connect()
    with pytest.raises(CameraError, match="unknown depth filters"):
        RealSenseCamera(RealSenseConfig(filters=("median",)), rs=FakeRealSense()).connect()
    with pytest.raises(CameraError, match="kinds are"):
        make_camera("kinect")


def test_end_of_a_frame_list() -> None:
    cam = _frames()
    with cam:
        assert len(list(cam.frames())) == 3
        with pytest.raises(EndOfStream):
            cam.read()


def test_device_listing() -> None:
    devs = list_realsense_devices(FakeRealSense(devices=2))
    assert len(devs) == 2 and devs[0]["serial"] == "123456789"
    mics = list_microphones(FakeSoundDevice(devices=2))
    assert [m["index"] for m in mics] == [0, 1]


def test_real_pyrealsense2_lists_no_devices_here() -> None:
    pytest.importorskip("pyrealsense2")
    assert list_realsense_devices() == []


# --------------------------------------------------------------------------- microphone


def _dominant_hz(x: np.ndarray, rate: int) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    return float(np.fft.rfftfreq(x.size, 1 / rate)[int(np.argmax(spectrum))])


def test_resample_keeps_the_tone_and_removes_aliases() -> None:
    rate = 48_000
    t = np.arange(rate) / rate
    tone = np.sin(2 * np.pi * 440 * t)
    out = resample(tone, rate, 16_000)
    assert out.size == 16_000 and out.dtype == np.float32
    assert _dominant_hz(out, 16_000) == pytest.approx(440, abs=2)
    high = resample(np.sin(2 * np.pi * 12_000 * t), rate, 16_000)  # above 8 kHz Nyquist
    assert float(np.sqrt(np.mean(high[200:-200] ** 2))) < 0.05
    np.testing.assert_array_equal(resample(tone[:10], rate, rate), tone[:10].astype(np.float32))


def test_microphone_gives_16k_mono_chunks_on_a_sample_clock() -> None:
    with Microphone(MicrophoneConfig(device="USB Mic", chunk_s=0.05), sd=FakeSoundDevice()) as mic:
        chunks = [mic.read() for _ in range(6)]
    assert mic.device_rate_hz == 48_000
    assert all(c.sample_rate_hz == 16_000 and len(c.samples) == 800 for c in chunks)
    assert [c.t for c in chunks] == pytest.approx([0.05 * i for i in range(6)])
    audio = np.concatenate([np.asarray(c.samples) for c in chunks])
    assert _dominant_hz(audio, 16_000) == pytest.approx(440, abs=10)


def test_microphone_missing_and_busy() -> None:
    with pytest.raises(MicrophoneError, match=r"no input device 'Blue Yeti'.*0: USB Mic 0"):
        Microphone(MicrophoneConfig(device="Blue Yeti"), sd=FakeSoundDevice()).connect()
    with pytest.raises(MicrophoneError, match="no default input device.*none"):
        Microphone(sd=FakeSoundDevice(devices=0)).connect()
    with pytest.raises(MicrophoneError, match="busy"):
        Microphone(sd=FakeSoundDevice(busy=True)).connect()
    with pytest.raises(MicrophoneError, match="connect"):
        Microphone(sd=FakeSoundDevice()).read()
