"""A real UR3e over RTDE (the ``ur_rtde`` package, optional extra ``hardware``).

``URRTDERobot`` implements ``nmm_hri.robot.base.Robot``: the executor drives it exactly like
the simulated arm. Every motion is sent asynchronously and then watched every
``poll_period_s``: a stop() request, a protective or emergency stop, a non-normal safety
mode, a lost connection or a timeout halts the arm (stopJ/stopL) and raises, so the
running program is aborted and the reason reported (``RobotStopped``, ``RobotFault``,
``RobotDisconnected``). Speeds and accelerations are clipped to the configured limits and
``last_command`` records what was really sent.

Safety on a lost process: with ``watchdog_hz > 0`` (the default) the RTDE control script
on the controller expects a kick at that rate; a background thread kicks it while this
object is connected. If the process dies, the kicks stop and the controller halts the arm
itself. (ur_rtde's watchdog; not yet exercised on a real arm by this project.)

Before a program runs on the real arm, ``nmm_hri.execute.twin.run_with_twin_check``
dry-runs it in the simulated twin from the arm's current joints and refuses it if the twin
finds a problem (the twin is the simulator's and the executor's: it lives beside them).

Vendor modules are reached through ``RTDEModules`` so unit tests replace them with fakes
at the vendor boundary (tests/hardware/fakes.py); nothing else in this file knows.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.api import MAX_TOOL_SPEED_M_S
from nmm_hri.errors import MissingExtraError
from nmm_hri.messages import (
    SceneState,
)
from nmm_hri.robot.base import (
    Mat4,
    Robot,
    RobotFault,
    RobotState,
    RobotStopped,
    requires_connection,
)
from nmm_hri.robot.grippers import Gripper, GripperConfig, ToolIOGripper, make_gripper
from nmm_hri.robot.kinematics import JOINT_LIMIT_RAD, TCP_OFFSET_M


class RobotDisconnected(RobotFault):
    """The RTDE connection to the controller was lost (cable, controller power, network)."""


# UR safety modes (RTDE ``safety_mode``), from the UR RTDE guide.
SAFETY_MODES = {
    1: "normal", 2: "reduced", 3: "protective stop", 4: "recovery", 5: "safeguard stop",
    6: "system emergency stop", 7: "robot emergency stop", 8: "violation", 9: "fault",
    10: "validate joint id", 11: "undefined", 12: "automatic mode safeguard stop",
    13: "system three-position enabling stop",
}
_SAFE_TO_MOVE = (1, 2)


# --------------------------------------------------------------------------- poses


def rotvec_to_matrix(rv: Sequence[float] | npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A UR rotation vector (axis * angle, radians) to a 3x3 rotation matrix (Rodrigues)."""
    r = np.asarray(rv, dtype=float)
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return np.eye(3)
    k = r / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R: npt.NDArray[np.float64] = np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (
        K @ K)
    return R


def matrix_to_rotvec(R: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """A 3x3 rotation matrix to a rotation vector, stable near 0 and pi."""
    R = np.asarray(R, dtype=float)
    cos = max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0))
    angle = math.acos(cos)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # axis from the largest diagonal of (R + I) / 2
        B = (R + np.eye(3)) / 2.0
        i = int(np.argmax(np.diag(B)))
        axis = B[:, i] / math.sqrt(max(B[i, i], 1e-12))
        return axis / np.linalg.norm(axis) * angle
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return axis / (2.0 * math.sin(angle)) * angle


def pose_to_ur(T_base_tool: Mat4) -> list[float]:
    """4x4 ``T_base_tool`` to a UR pose [x, y, z, rx, ry, rz] (metres, rotation vector)."""
    T = np.asarray(T_base_tool, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RobotFault(f"a tool pose must be a finite 4x4 matrix, got shape {T.shape}")
    return [float(v) for v in (*T[:3, 3], *matrix_to_rotvec(T[:3, :3]))]


def ur_to_pose(p: Sequence[float] | npt.NDArray[np.float64]) -> Mat4:
    T = np.eye(4)
    T[:3, 3] = p[:3]
    T[:3, :3] = rotvec_to_matrix(p[3:6])
    return T


# --------------------------------------------------------------------------- config


@dataclass(frozen=True)
class URConfig:
    """How to reach the arm and the limits every command is clipped to.

    host: the controller's IP. Speeds: joint rad/s, tool m/s; accelerations rad/s^2, m/s^2.
    blend_radius_m: corner blend between segments of a path (shrunk on short segments).
    tcp_offset_m: the TCP along the flange z axis (set on the controller at connect, so
    its poses and ours mean the same point). watchdog_hz: 0 disables the RTDE watchdog.
    """

    host: str = "192.168.1.10"
    frequency_hz: float = 500.0
    max_joint_speed_rad_s: float = 1.05
    max_joint_accel_rad_s2: float = 1.4
    max_tool_speed_m_s: float = MAX_TOOL_SPEED_M_S
    max_tool_accel_m_s2: float = 1.0
    blend_radius_m: float = 0.01
    stop_joint_decel_rad_s2: float = 2.0
    stop_tool_decel_m_s2: float = 2.0
    tcp_offset_m: float = TCP_OFFSET_M
    poll_period_s: float = 0.01
    start_grace_s: float = 0.25
    move_timeout_s: float = 60.0
    watchdog_hz: float = 10.0
    joint_tolerance_rad: float = 0.01
    grasp_search_radius_m: float = 0.06
    gripper: GripperConfig = field(default_factory=GripperConfig)


@dataclass(frozen=True)
class RTDEModules:
    """The three vendor constructors, each ``f(host, ...) -> interface``."""

    control: Callable[..., Any]
    receive: Callable[..., Any]
    io: Callable[..., Any] | None = None


def load_rtde_modules() -> RTDEModules:
    """The real ur_rtde interfaces (raises MissingExtraError with the pip line)."""
    try:
        import rtde_control
        import rtde_io
        import rtde_receive
    except ImportError:
        raise MissingExtraError("ur_rtde", "hardware") from None
    return RTDEModules(rtde_control.RTDEControlInterface, rtde_receive.RTDEReceiveInterface,
                       rtde_io.RTDEIOInterface)


# --------------------------------------------------------------------------- robot


class URRTDERobot(Robot):
    """A UR3e (or any e-series arm) over RTDE. Use as a context manager."""

    def __init__(self, config: URConfig | None = None, *, gripper: Gripper | None = None,
                 rtde: RTDEModules | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        super().__init__()
        self.config = config or URConfig()
        self._gripper = gripper
        self._rtde = rtde
        self._clock = clock
        self._sleep = sleep
        self._control: Any = None
        self._receive: Any = None
        self._io: Any = None
        self._lock = threading.RLock()
        self._stop_event = threading.Event()
        self._motion: str | None = None  # "joint" or "line" while a move runs
        self._kicker: threading.Thread | None = None
        self._kicker_quit = threading.Event()
        self.last_command: dict[str, Any] = {}
        self.last_fault: str | None = None
        self.scene: SceneState | None = None  # to name what a grasp holds (set by the caller)
        self._holding: str | None = None

    # ------------------------------------------------------------------ lifecycle
    @property
    def gripper(self) -> Gripper:
        if self._gripper is None:
            self._gripper = make_gripper(self.config.gripper)
        return self._gripper

    def connect(self) -> None:
        if self.connected:
            return
        rtde = self._rtde or load_rtde_modules()
        host = self.config.host
        try:
            self._receive = rtde.receive(host)
            self._control = rtde.control(host)
            self._io = rtde.io(host) if rtde.io is not None else None
        except RuntimeError as exc:
            self._close_interfaces()
            raise RobotDisconnected(
                f"could not connect to the UR arm at {host}: {exc}. Check the network cable, "
                "that the controller is on and in remote control, and the IP "
                "(nmm-hri doctor --robot HOST)") from None
        with self._lock:
            self._control.setTcp([0.0, 0.0, self.config.tcp_offset_m, 0.0, 0.0, 0.0])
        gripper = self.gripper
        if isinstance(gripper, ToolIOGripper):
            gripper.io = self._io
        gripper.connect()
        self._stop_event.clear()
        self.last_fault = None
        super().connect()
        if self.config.watchdog_hz > 0:
            with self._lock:
                self._control.setWatchdog(self.config.watchdog_hz)
            self._kicker_quit.clear()
            self._kicker = threading.Thread(target=self._kick_loop, name="ur-watchdog",
                                            daemon=True)
            self._kicker.start()

    def disconnect(self) -> None:
        self._kicker_quit.set()
        if self._kicker is not None:
            self._kicker.join(timeout=1.0)
            self._kicker = None
        try:
            if self._gripper is not None:
                self._gripper.disconnect()
        finally:
            if self._control is not None:
                try:
                    with self._lock:
                        self._control.stopScript()
                except RuntimeError:
                    pass
            self._close_interfaces()
            super().disconnect()

    def _close_interfaces(self) -> None:
        for iface in (self._control, self._receive, self._io):
            if iface is not None:
                with contextlib.suppress(RuntimeError):
                    iface.disconnect()
        self._control = self._receive = self._io = None

    def _kick_loop(self) -> None:
        period = 0.5 / self.config.watchdog_hz
        while not self._kicker_quit.wait(period):
            try:
                with self._lock:
                    if self._control is None:
                        return
                    self._control.kickWatchdog()
            except RuntimeError:
                return

    # ------------------------------------------------------------------ state
    @requires_connection
    def state(self) -> RobotState:
        with self._lock:
            q = tuple(float(v) for v in self._receive.getActualQ())
            pose = self._receive.getActualTCPPose()
            t = float(self._receive.getTimestamp())
        return RobotState(joints_rad=q, T_base_tool=ur_to_pose(pose),
                          gripper_width_m=self.gripper.width(), holding=self._holding, t=t)

    def fault(self) -> str | None:
        """Why the arm cannot move now, in words (None when it can)."""
        if self._control is None or self._receive is None:
            return "the robot is not connected"
        try:
            with self._lock:
                if not (self._receive.isConnected() and self._control.isConnected()):
                    return f"lost the connection to the UR arm at {self.config.host}"
                if self._receive.isEmergencyStopped():
                    return "emergency stop: release the e-stop button and restart the arm"
                if self._receive.isProtectiveStopped():
                    return ("protective stop: the arm hit something or exceeded a limit; "
                            "clear it on the teach pendant before the next command")
                mode = int(self._receive.getSafetyMode())
        except RuntimeError as exc:
            return f"lost the connection to the UR arm at {self.config.host} ({exc})"
        if mode not in _SAFE_TO_MOVE:
            return f"the arm is in safety mode '{SAFETY_MODES.get(mode, mode)}'"
        return None

    # ------------------------------------------------------------------ stop
    def stop(self) -> None:
        """Halt at once; safe from any thread. The running move raises RobotStopped."""
        self._stop_event.set()
        self._halt(self._motion or "joint")

    def clear_stop(self) -> None:
        self._stop_event.clear()

    def _halt(self, kind: str) -> None:
        control = self._control
        if control is None:
            return
        got = self._lock.acquire(timeout=0.2)  # never wait long to stop: call regardless
        try:
            if kind == "line":
                control.stopL(self.config.stop_tool_decel_m_s2)
            else:
                control.stopJ(self.config.stop_joint_decel_rad_s2)
        except RuntimeError:
            # the script is gone; the controller's watchdog halts the arm
            self.last_fault = self.last_fault or "stop could not be sent: connection lost"
        finally:
            if got:
                self._lock.release()

    # ------------------------------------------------------------------ motion
    def _clip(self, value: float, limit: float, name: str) -> float:
        if not math.isfinite(value) or value <= 0:
            raise RobotFault(f"{name} must be a positive number, got {value}")
        return min(value, limit)

    def _run(self, kind: str, describe: str, issue: Callable[[], bool],
             arrived: Callable[[], bool]) -> None:
        if self._stop_event.is_set():
            self._stop_event.clear()
            raise RobotStopped(f"{describe}: not started, a stop was requested")
        problem = self.fault()
        if problem:
            self.last_fault = problem
            raise (RobotDisconnected if "connection" in problem else RobotFault)(
                f"{describe} refused: {problem}")
        with self._lock:
            accepted = issue()
        if not accepted:
            raise RobotFault(f"the controller refused {describe}")
        self._motion = kind
        t0 = self._clock()
        try:
            while True:
                if self._stop_event.is_set():
                    self._halt(kind)
                    self._stop_event.clear()
                    raise RobotStopped(f"{describe}: stopped on request, the arm is holding still")
                problem = self.fault()
                if problem:
                    self.last_fault = problem
                    self._halt(kind)
                    cls = RobotDisconnected if "connection" in problem else RobotFault
                    raise cls(f"{describe} aborted: {problem}")
                with self._lock:
                    running = bool(self._control.getAsyncOperationProgressEx()
                                   .isAsyncOperationRunning())
                elapsed = self._clock() - t0
                if not running and (arrived() or elapsed > self.config.start_grace_s):
                    break
                if elapsed > self.config.move_timeout_s:
                    self._halt(kind)
                    raise RobotFault(f"{describe} did not finish in "
                                     f"{self.config.move_timeout_s:.0f} s; the arm was stopped")
                self._sleep(self.config.poll_period_s)
        finally:
            self._motion = None
        if not arrived():
            problem = self.fault() or "the controller ended the move before its target"
            self.last_fault = problem
            raise RobotFault(f"{describe} did not reach its target: {problem}")

    def _joints_near(self, q: Sequence[float]) -> bool:
        with self._lock:
            actual = np.asarray(self._receive.getActualQ(), dtype=float)
        return bool(np.max(np.abs(actual - np.asarray(q))) < self.config.joint_tolerance_rad)

    def _pose_near(self, p: Sequence[float]) -> bool:
        with self._lock:
            actual = np.asarray(self._receive.getActualTCPPose(), dtype=float)
        T_a, T_b = ur_to_pose(actual), ur_to_pose(p)
        dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
        cos = (float(np.trace(T_a[:3, :3].T @ T_b[:3, :3])) - 1.0) / 2.0
        return dp < 0.002 and math.acos(max(-1.0, min(1.0, cos))) < 0.01

    @staticmethod
    def _check_joints(q: Sequence[float]) -> list[float]:
        goal = [float(v) for v in q]
        if len(goal) != 6 or not all(math.isfinite(v) for v in goal):
            raise RobotFault(f"a joint target needs 6 finite angles, got {q!r}")
        if any(abs(v) > JOINT_LIMIT_RAD for v in goal):
            raise RobotFault("a joint target is beyond +-360 degrees")
        return goal

    @requires_connection
    def move_joints(self, q: Sequence[float], speed: float = 1.0, accel: float = 1.4) -> None:
        goal = self._check_joints(q)
        v = self._clip(speed, self.config.max_joint_speed_rad_s, "joint speed")
        a = self._clip(accel, self.config.max_joint_accel_rad_s2, "joint acceleration")
        self.last_command = {"cmd": "moveJ", "q": goal, "speed": v, "accel": a}
        self._run("joint", "joint move", lambda: self._control.moveJ(goal, v, a, True),
                  lambda: self._joints_near(goal))

    @requires_connection
    def move_joint_path(self, qs: Sequence[Sequence[float]], speed: float = 1.0,
                        accel: float = 1.4, blend_rad: float = 0.05) -> None:
        """Joint moves through qs with blends between them (UR movej with blend radius)."""
        goals = [self._check_joints(q) for q in qs]
        if not goals:
            return
        v = self._clip(speed, self.config.max_joint_speed_rad_s, "joint speed")
        a = self._clip(accel, self.config.max_joint_accel_rad_s2, "joint acceleration")
        path = [[*g, v, a, blend_rad if i < len(goals) - 1 else 0.0]
                for i, g in enumerate(goals)]
        self.last_command = {"cmd": "moveJ(path)", "path": path}
        self._run("joint", "joint path", lambda: self._control.moveJ(path, True),
                  lambda: self._joints_near(goals[-1]))

    @requires_connection
    def move_pose(self, T_base_tool: Mat4, speed: float = 0.1, accel: float = 0.5) -> None:
        target = pose_to_ur(T_base_tool)
        v = self._clip(speed, self.config.max_tool_speed_m_s, "tool speed")
        a = self._clip(accel, self.config.max_tool_accel_m_s2, "tool acceleration")
        self.last_command = {"cmd": "moveL", "pose": target, "speed": v, "accel": a}
        self._run("line", "linear move", lambda: self._control.moveL(target, v, a, True),
                  lambda: self._pose_near(target))

    def blend_radii(self, poses: Sequence[Sequence[float]]) -> list[float]:
        """Blend radius at each waypoint: the configured one, shrunk to under half of the
        shorter neighbouring segment (UR refuses overlapping blends); 0 at the last."""
        with self._lock:
            start = list(self._receive.getActualTCPPose())
        points = [np.asarray(start[:3])] + [np.asarray(p[:3]) for p in poses]
        radii = []
        for i in range(1, len(points)):
            if i == len(points) - 1:
                radii.append(0.0)
                continue
            shorter = min(float(np.linalg.norm(points[i] - points[i - 1])),
                          float(np.linalg.norm(points[i + 1] - points[i])))
            radii.append(min(self.config.blend_radius_m, 0.45 * shorter))
        return radii

    @requires_connection
    def move_path(self, poses: Sequence[Mat4], speed: float = 0.1, accel: float = 0.5) -> None:
        targets = [pose_to_ur(T) for T in poses]
        if not targets:
            return
        v = self._clip(speed, self.config.max_tool_speed_m_s, "tool speed")
        a = self._clip(accel, self.config.max_tool_accel_m_s2, "tool acceleration")
        radii = self.blend_radii(targets)
        path = [[*p, v, a, r] for p, r in zip(targets, radii, strict=True)]
        self.last_command = {"cmd": "moveL(path)", "path": path}
        self._run("line", "linear path", lambda: self._control.moveL(path, True),
                  lambda: self._pose_near(targets[-1]))

    @requires_connection
    def set_gripper(self, width_m: float, speed: float = 0.1, force_n: float = 35.0) -> float:
        if self._stop_event.is_set():
            self._stop_event.clear()
            raise RobotStopped("gripper move: not started, a stop was requested")
        width = float(np.clip(width_m, 0.0, self.gripper.stroke_m))
        reached = self.gripper.move(width, speed, force_n)
        closing = width < reached - 1e-4 or width <= 1e-3
        if closing and self.gripper.object_detected():
            self._holding = self._object_at_tool() or "unknown object"
        elif not closing:
            self._holding = None
        return reached

    def _object_at_tool(self) -> str | None:
        if self.scene is None:
            return None
        with self._lock:
            p = np.asarray(self._receive.getActualTCPPose()[:3], dtype=float)
        best, best_d = None, self.config.grasp_search_radius_m
        for o in self.scene.objects:
            d = float(np.linalg.norm(np.asarray(o.position) - p))
            if d < best_d:
                best, best_d = o.id, d
        return best

    @requires_connection
    def wait(self, seconds: float) -> None:
        end = self._clock() + max(0.0, seconds)
        while self._clock() < end:
            if self._stop_event.is_set():
                self._stop_event.clear()
                raise RobotStopped("stopped on request while waiting")
            problem = self.fault()
            if problem:
                self.last_fault = problem
                raise RobotFault(f"while waiting: {problem}")
            self._sleep(min(self.config.poll_period_s, max(0.0, end - self._clock())))


__all__ = [
    "SAFETY_MODES", "RTDEModules", "RobotDisconnected", "URConfig", "URRTDERobot",
    "load_rtde_modules", "matrix_to_rotvec", "pose_to_ur", "rotvec_to_matrix", "ur_to_pose",
]

