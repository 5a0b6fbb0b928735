"""Fakes at the vendor-API boundary: ur_rtde's three interfaces, a pyrealsense2 module with
a pipeline, a sounddevice module, and the Robotiq URCap socket.

They imitate the calls our drivers make, with the vendor's names and signatures, and let a
test inject faults (protective stop, lost connection, busy device). Unit tests only: a
fake passing says our plumbing is right, never that hardware works.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from nmm_hri.robot.kinematics import Q_HOME, fk_flange
from nmm_hri.robot.ur_rtde import RTDEModules, matrix_to_rotvec, ur_to_pose

# --------------------------------------------------------------------------- ur_rtde


@dataclass
class _Motion:
    kind: str
    q0: np.ndarray
    q1: np.ndarray
    t0: float
    duration: float


@dataclass
class FakeURController:
    """One simulated controller shared by the fake control/receive/io interfaces.

    Motions interpolate joints linearly in time (moveL targets are solved by the test's
    IK and given as joints, see FakeRTDEControl.moveL). time_scale > 1 runs faster than
    the commanded speeds."""

    q: np.ndarray = field(default_factory=lambda: np.array(Q_HOME))
    tcp_offset: list[float] = field(default_factory=lambda: [0.0] * 6)
    time_scale: float = 4.0
    reachable: bool = True
    connected: bool = True
    protective_stopped: bool = False
    emergency_stopped: bool = False
    safety_mode: int = 1
    refuse_connect: bool = False
    motion: _Motion | None = None
    log: list[tuple[Any, ...]] = field(default_factory=list)
    tool_outputs: dict[int, bool] = field(default_factory=dict)
    watchdog_hz: float = 0.0
    watchdog_kicks: int = 0
    faults_at: list[tuple[float, str]] = field(default_factory=list)  # (t, "pstop"/"drop")
    lock: threading.Lock = field(default_factory=threading.Lock)

    def _update(self) -> None:
        now = time.monotonic()
        for t, what in list(self.faults_at):
            if now >= t:
                self.faults_at.remove((t, what))
                self._freeze(now)
                if what == "pstop":
                    self.protective_stopped, self.safety_mode = True, 3
                elif what == "estop":
                    self.emergency_stopped, self.safety_mode = True, 7
                else:
                    self.connected = False
        m = self.motion
        if m is None:
            return
        s = min(1.0, (now - m.t0) / max(m.duration, 1e-9))
        self.q = m.q0 + s * (m.q1 - m.q0)
        if s >= 1.0:
            self.motion = None

    def _freeze(self, now: float) -> None:
        m = self.motion
        if m is not None:
            s = min(1.0, (now - m.t0) / max(m.duration, 1e-9))
            self.q = m.q0 + s * (m.q1 - m.q0)
            self.motion = None

    def start(self, kind: str, q1: np.ndarray, duration: float) -> None:
        self._update()
        self.motion = _Motion(kind, self.q.copy(), np.asarray(q1, float), time.monotonic(),
                              duration / self.time_scale)

    def tcp_pose(self) -> list[float]:
        T = fk_flange(self.q)
        off = np.eye(4)
        off[:3, 3] = self.tcp_offset[:3]
        T = T @ off
        return [*T[:3, 3], *matrix_to_rotvec(T[:3, :3])]

    def inject(self, what: str, after_s: float) -> None:
        self.faults_at.append((time.monotonic() + after_s, what))


def _ik(pose: list[float], q_ref: np.ndarray, tcp: float) -> np.ndarray:
    from nmm_hri.robot.kinematics import ik_tool

    res = ik_tool(ur_to_pose(pose), q_ref, tcp_offset_m=tcp)
    if res.q is None:
        raise RuntimeError("fake controller: pose unreachable")
    return np.asarray(res.q)


class FakeRTDEControl:
    def __init__(self, controller: FakeURController, hostname: str, *args: Any) -> None:
        if controller.refuse_connect:
            raise RuntimeError(f"Could not connect to {hostname}: Connection refused")
        self.c = controller

    def _alive(self) -> None:
        if not self.c.connected:
            raise RuntimeError("RTDE control interface: not connected")

    # pybind overloads: moveJ(q, speed, acc, async) and moveJ(path, async)
    def moveJ(self, *args: Any) -> bool:
        self._alive()
        c = self.c
        c._update()
        if c.protective_stopped or c.emergency_stopped:
            return False
        if isinstance(args[0][0], list | tuple):
            path, _async = args[0], args[1] if len(args) > 1 else False
            c.log.append(("moveJ(path)", [list(p) for p in path]))
            q1, speed = np.asarray(path[-1][:6]), path[-1][6]
        else:
            q1, speed = np.asarray(args[0]), args[1]
            c.log.append(("moveJ", list(args[0]), args[1], args[2]))
        dist = float(np.max(np.abs(q1 - c.q)))
        c.start("joint", q1, dist / max(speed, 1e-6))
        return True

    def moveL(self, *args: Any) -> bool:
        self._alive()
        c = self.c
        c._update()
        if c.protective_stopped or c.emergency_stopped:
            return False
        if isinstance(args[0][0], list | tuple):
            path = args[0]
            c.log.append(("moveL(path)", [list(p) for p in path]))
            target, speed = list(path[-1][:6]), path[-1][6]
        else:
            target, speed = list(args[0]), args[1]
            c.log.append(("moveL", list(args[0]), args[1], args[2]))
        q1 = _ik(target, c.q, c.tcp_offset[2])
        p0 = np.asarray(c.tcp_pose()[:3])
        dist = float(np.linalg.norm(np.asarray(target[:3]) - p0))
        c.start("line", q1, max(dist / max(speed, 1e-6), 0.05))
        return True

    def stopJ(self, a: float = 2.0, asynchronous: bool = False) -> None:
        self._alive()
        with self.c.lock:
            self.c._freeze(time.monotonic())
            self.c.log.append(("stopJ", a))

    def stopL(self, a: float = 10.0, asynchronous: bool = False) -> None:
        self._alive()
        with self.c.lock:
            self.c._freeze(time.monotonic())
            self.c.log.append(("stopL", a))

    def getAsyncOperationProgressEx(self) -> Any:
        self._alive()
        self.c._update()
        running = self.c.motion is not None
        return SimpleNamespace(isAsyncOperationRunning=lambda: running)

    def isConnected(self) -> bool:
        return self.c.connected

    def setTcp(self, pose: list[float]) -> bool:
        self.c.tcp_offset = list(pose)
        return True

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:
        self.c.watchdog_hz = min_frequency
        return True

    def kickWatchdog(self) -> bool:
        self._alive()
        self.c.watchdog_kicks += 1
        return True

    def triggerProtectiveStop(self) -> bool:
        self.c.protective_stopped = True
        return True

    def stopScript(self) -> None:
        self._alive()
        self.c.log.append(("stopScript",))

    def disconnect(self) -> None:
        pass


class FakeRTDEReceive:
    def __init__(self, controller: FakeURController, hostname: str, *args: Any) -> None:
        if controller.refuse_connect:
            raise RuntimeError(f"Could not connect to {hostname}: Connection refused")
        self.c = controller

    def getActualQ(self) -> list[float]:
        self.c._update()
        return [float(v) for v in self.c.q]

    def getActualTCPPose(self) -> list[float]:
        self.c._update()
        return self.c.tcp_pose()

    def getTimestamp(self) -> float:
        return time.monotonic()

    def isConnected(self) -> bool:
        self.c._update()
        return self.c.connected

    def isProtectiveStopped(self) -> bool:
        self.c._update()
        return self.c.protective_stopped

    def isEmergencyStopped(self) -> bool:
        return self.c.emergency_stopped

    def getSafetyMode(self) -> int:
        return self.c.safety_mode

    def disconnect(self) -> None:
        pass


class FakeRTDEIO:
    def __init__(self, controller: FakeURController, hostname: str) -> None:
        self.c = controller

    def setToolDigitalOut(self, output_id: int, level: bool) -> bool:
        self.c.tool_outputs[output_id] = level
        return True

    def disconnect(self) -> None:
        pass


def fake_rtde(controller: FakeURController) -> RTDEModules:
    return RTDEModules(
        control=lambda host, *a: FakeRTDEControl(controller, host, *a),
        receive=lambda host, *a: FakeRTDEReceive(controller, host, *a),
        io=lambda host: FakeRTDEIO(controller, host),
    )


# --------------------------------------------------------------------------- Robotiq


class FakeRobotiqSocket:
    """The URCap's ASCII server: SET/GET of ACT, GTO, POS, SPE, FOR; PRE, OBJ, STA.

    object_at_pos: where closing fingers meet an object (None: nothing between them)."""

    def __init__(self, object_at_pos: int | None = None) -> None:
        self.vars = {"ACT": 0, "GTO": 0, "POS": 0, "PRE": 0, "SPE": 0, "FOR": 0, "OBJ": 3,
                     "STA": 0}
        self.object_at_pos = object_at_pos
        self.sent: list[str] = []
        self._reply = b""
        self.closed = False

    def settimeout(self, value: float | None) -> None:
        pass

    def sendall(self, data: bytes) -> None:
        line = data.decode().strip()
        self.sent.append(line)
        parts = line.split()
        if parts[0] == "SET":
            var, value = parts[1], int(parts[2])
            self.vars[var] = value
            if var == "ACT" and value == 1:
                self.vars["STA"] = 3
            if var == "POS":
                self.vars["PRE"] = value
                stop = value
                if self.object_at_pos is not None and value > self.object_at_pos:
                    stop = self.object_at_pos
                self.vars["POS"] = stop
                self.vars["OBJ"] = 2 if stop != value else 3
            self._reply = b"ack\n"
        else:
            self._reply = f"{parts[1]} {self.vars[parts[1]]}\n".encode()

    def recv(self, size: int) -> bytes:
        out, self._reply = self._reply, b""
        return out

    def close(self) -> None:
        self.closed = True


# --------------------------------------------------------------------------- pyrealsense2


class _Enum:
    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, item: str) -> str:
        return f"{self._name}.{item}"


class _Data:
    def __init__(self, array: np.ndarray, fmt: str, ts_ms: float) -> None:
        self.array, self.fmt, self.ts_ms = array, fmt, ts_ms

    def get_data(self) -> np.ndarray:
        return self.array

    def get_timestamp(self) -> float:
        return self.ts_ms

    def get_profile(self) -> Any:
        return SimpleNamespace(format=lambda: self.fmt)

    def __bool__(self) -> bool:
        return True


class _FrameSet:
    def __init__(self, depth: _Data, colour: _Data) -> None:
        self.depth, self.colour = depth, colour

    def get_depth_frame(self) -> _Data:
        return self.depth

    def get_color_frame(self) -> _Data:
        return self.colour


class FakeRealSense:
    """A pyrealsense2 stand-in: one D435-like device that renders a tilted plane and a box,
    with a device clock at 30 fps. Recording writes an .npz; playback reads it."""

    def __init__(self, width: int = 64, height: int = 48, *, devices: int = 1,
                 busy: bool = False) -> None:
        self.width, self.height = width, height
        self.n_devices, self.busy = devices, busy
        self.stream, self.format = _Enum("stream"), _Enum("format")
        self.camera_info = _Enum("camera_info")
        self.filters_run: list[str] = []
        self.started: list[Any] = []
        fake = self

        class config:
            def __init__(self) -> None:
                self.streams: list[tuple[Any, ...]] = []
                self.record: str | None = None
                self.play: str | None = None
                self.serial: str | None = None

            def enable_stream(self, *args: Any) -> None:
                self.streams.append(args)

            def enable_device(self, serial: str) -> None:
                self.serial = serial

            def enable_record_to_file(self, path: str) -> None:
                self.record = path

            def enable_device_from_file(self, path: str, repeat_playback: bool = True) -> None:
                self.play = path

        class pipeline:
            def __init__(self) -> None:
                self.cfg: Any = None
                self.i = 0
                self.recorded: list[tuple[np.ndarray, np.ndarray, float]] = []
                self.playback: list[tuple[np.ndarray, np.ndarray, float]] | None = None

            def start(self, cfg: Any) -> Any:
                if fake.busy:
                    raise RuntimeError("xioctl(VIDIOC_S_FMT) failed Last Error: Device or "
                                       "resource busy")
                if cfg.play is None and fake.n_devices == 0:
                    raise RuntimeError("No device connected")
                self.cfg = cfg
                fake.started.append(cfg)
                if cfg.play is not None:
                    z = np.load(cfg.play)
                    self.playback = list(zip(z["depth"], z["colour"], z["ts"], strict=True))
                return fake._profile()

            def wait_for_frames(self, timeout_ms: int = 5000) -> _FrameSet:
                if self.playback is not None:
                    if self.i >= len(self.playback):
                        raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
                    d, c, ts = self.playback[self.i]
                else:
                    d, c, ts = fake._render(self.i)
                    if self.cfg.record:
                        self.recorded.append((d, c, ts))
                self.i += 1
                return _FrameSet(_Data(d, fake.format.z16, ts), _Data(c, fake.format.rgb8, ts))

            def stop(self) -> None:
                if self.cfg is not None and self.cfg.record and self.recorded:
                    d, c, ts = zip(*self.recorded, strict=True)
                    with Path(self.cfg.record).open("wb") as f:
                        np.savez(f, depth=np.array(d), colour=np.array(c), ts=np.array(ts))

        class align:
            def __init__(self, to: Any) -> None:
                self.to = to

            def process(self, frames: _FrameSet) -> _FrameSet:
                return frames

        def _filter(name: str) -> Any:
            class _F:
                def __init__(self, *args: Any) -> None:
                    self.args = args

                def process(self, frame: _Data) -> _Data:
                    fake.filters_run.append(name)
                    return frame
            return _F

        self.config, self.pipeline, self.align = config, pipeline, align
        self.spatial_filter = _filter("spatial")
        self.temporal_filter = _filter("temporal")
        self.hole_filling_filter = _filter("hole_filling")
        self.disparity_transform = _filter("disparity")

    def _render(self, i: int) -> tuple[np.ndarray, np.ndarray, float]:
        h, w = self.height, self.width
        v, u = np.mgrid[0:h, 0:w]
        depth_mm = (800 + 2 * v + 20 * math.sin(i / 5)).astype(np.uint16)
        depth_mm[h // 3: h // 2, w // 3: w // 2] = 600  # a box nearer the camera
        colour = np.zeros((h, w, 3), np.uint8)
        colour[..., 0] = (u * 4) % 256
        colour[..., 1] = (v * 4) % 256
        colour[..., 2] = i % 256
        return depth_mm, colour, 1_000_000.0 + i * 1000.0 / 30.0

    def _profile(self) -> Any:
        w, h = self.width, self.height
        intr = SimpleNamespace(width=w, height=h, fx=0.96 * w, fy=0.96 * w, ppx=w / 2 - 0.5,
                               ppy=h / 2 - 0.5, coeffs=[0.0] * 5)
        video = SimpleNamespace(get_intrinsics=lambda: intr)
        stream = SimpleNamespace(as_video_stream_profile=lambda: video)
        sensor = SimpleNamespace(get_depth_scale=lambda: 0.001)
        playback = SimpleNamespace(set_real_time=lambda flag: None)
        device = SimpleNamespace(first_depth_sensor=lambda: sensor, as_playback=lambda: playback)
        return SimpleNamespace(get_device=lambda: device, get_stream=lambda s: stream)

    def context(self) -> Any:
        fake = self

        class _Dev:
            def supports(self, field: str) -> bool:
                return True

            def get_info(self, field: str) -> str:
                return {"camera_info.name": "Intel RealSense D435I",
                        "camera_info.serial_number": "123456789",
                        "camera_info.firmware_version": "5.16.0.1",
                        "camera_info.usb_type_descriptor": "3.2"}[field]

        return SimpleNamespace(query_devices=lambda: [_Dev() for _ in range(fake.n_devices)])


# --------------------------------------------------------------------------- sounddevice


class FakePortAudioError(Exception):
    pass


class FakeSoundDevice:
    """A sounddevice stand-in: one 48 kHz stereo microphone playing a 440 Hz tone."""

    PortAudioError = FakePortAudioError

    def __init__(self, *, devices: int = 1, busy: bool = False, rate: int = 48_000) -> None:
        self.n, self.busy, self.rate = devices, busy, rate
        self.streams: list[Any] = []

    def query_devices(self, device: Any = None, kind: str | None = None) -> Any:
        devs = [{"name": f"USB Mic {i}", "index": i, "max_input_channels": 2,
                 "default_samplerate": float(self.rate)} for i in range(self.n)]
        if kind is None:
            return devs
        if device is None:
            if not devs:
                raise FakePortAudioError("Error querying device -1")
            return devs[0]
        matches = [d for d in devs if d["index"] == device or
                   (isinstance(device, str) and device in d["name"])]
        if not matches:
            raise ValueError(f"No input device matching {device!r}")
        return matches[0]

    def InputStream(self, **kwargs: Any) -> Any:
        fake = self
        if self.busy:
            raise FakePortAudioError("Error opening InputStream: Device unavailable [PaErrorCode "
                                     "-9985]")

        class _Stream:
            def __init__(self) -> None:
                self.kw = kwargs
                self.alive = False
                self.thread: threading.Thread | None = None

            def start(self) -> None:
                self.alive = True
                self.thread = threading.Thread(target=self._run, daemon=True)
                self.thread.start()

            def _run(self) -> None:
                n = self.kw["blocksize"]
                rate = self.kw["samplerate"]
                k = 0
                while self.alive:
                    t = (k * n + np.arange(n)) / rate
                    tone = 0.5 * np.sin(2 * np.pi * 440.0 * t).astype(np.float32)
                    self.kw["callback"](np.stack([tone, tone], axis=1), n, None, None)
                    k += 1
                    time.sleep(n / rate)  # real time, like a device

            def stop(self) -> None:
                self.alive = False
                if self.thread:
                    self.thread.join()

            def close(self) -> None:
                pass

        stream = _Stream()
        fake.streams.append(stream)
        return stream
