"""Gripper drivers for the real UR3e: Robotiq over its URCap socket, or a tool digital output.

Widths are the distance between the finger pads in metres (0 = closed). A driver is chosen
by name from a ``GripperConfig`` (``GRIPPERS`` is the registry), so a config file or the
command line picks it without code.

- ``robotiq``: the Robotiq URCap's ASCII server on the robot (TCP port 63352):
  ``SET ACT 1``, ``SET POS n`` (0 open .. 255 closed), ``SET SPE n``, ``SET FOR n``,
  ``SET GTO 1``, ``GET POS``, ``GET OBJ`` (3 = at the requested position, 1/2 = stopped on
  an object), ``GET STA`` (3 = activated). The URCap must be installed and the gripper
  activated once on the teach pendant.
- ``tool_io``: a pneumatic or simple electric gripper on a tool digital output; it is
  open or closed, nothing in between.
- ``none``: no gripper (a camera calibration rig, or a pointing-only arm).
"""

from __future__ import annotations

import abc
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from nmm_hri.api import GRIPPER_MAX_OPENING_M
from nmm_hri.errors import RobotError


class GripperError(RobotError):
    """The gripper did not answer, refused a command or is not activated."""


@dataclass(frozen=True)
class GripperConfig:
    """Which gripper is on the flange and how to reach it.

    kind: a key of ``GRIPPERS``. host/port: the Robotiq URCap socket (the robot's IP).
    stroke_m: full opening. tool_output: the tool digital output for ``tool_io``;
    close_level: the output level that closes it; settle_s: time a tool-I/O gripper needs.
    """

    kind: str = "robotiq"
    host: str = "192.168.1.10"
    port: int = 63352
    stroke_m: float = GRIPPER_MAX_OPENING_M
    timeout_s: float = 2.0
    move_timeout_s: float = 5.0
    tool_output: int = 0
    close_level: bool = True
    settle_s: float = 0.5


class Gripper(abc.ABC):
    """connect, move, read width, disconnect."""

    stroke_m: float = GRIPPER_MAX_OPENING_M

    def connect(self) -> None:  # noqa: B027  (optional hook)
        """Open the link to the gripper (and activate it if needed)."""

    def disconnect(self) -> None:  # noqa: B027  (optional hook)
        """Close the link."""

    @abc.abstractmethod
    def move(self, width_m: float, speed_m_s: float = 0.1, force_n: float = 35.0) -> float:
        """Move to width_m, stopping on contact; blocks; returns the width reached (m)."""

    @abc.abstractmethod
    def width(self) -> float:
        """The current opening in metres."""

    def object_detected(self) -> bool:
        """True when the last move stopped on an object before its target."""
        return False

    def stop(self) -> None:  # noqa: B027  (optional hook)
        """Stop the fingers where they are (best effort)."""


class NoGripper(Gripper):
    """A flange without a gripper: every move is refused."""

    stroke_m = 0.0

    def move(self, width_m: float, speed_m_s: float = 0.1, force_n: float = 35.0) -> float:
        raise GripperError("no gripper is configured (gripper.kind = 'none')")

    def width(self) -> float:
        return 0.0


class _Socket(Protocol):
    def sendall(self, data: bytes, /) -> Any: ...
    def recv(self, size: int, /) -> bytes: ...
    def close(self) -> None: ...
    def settimeout(self, value: float | None, /) -> None: ...


SocketFactory = Callable[[tuple[str, int], float], _Socket]


def _default_socket(address: tuple[str, int], timeout: float) -> _Socket:
    return socket.create_connection(address, timeout=timeout)


class RobotiqSocketGripper(Gripper):
    """A Robotiq 2F-85/2F-140/Hand-E through the URCap's socket server (port 63352)."""

    # the 2F-85's position register runs 0..255 but its fingers meet near 230
    POS_OPEN = 0
    POS_CLOSED = 255

    def __init__(self, config: GripperConfig, socket_factory: SocketFactory | None = None,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self.stroke_m = config.stroke_m
        self._factory = socket_factory or _default_socket
        self._sock: _Socket | None = None
        self._sleep = sleep
        self._object = False

    # ------------------------------------------------------------------ protocol
    def connect(self) -> None:
        address = (self.config.host, self.config.port)
        try:
            self._sock = self._factory(address, self.config.timeout_s)
        except OSError as exc:
            raise GripperError(
                f"no Robotiq gripper server at {address[0]}:{address[1]} ({exc}); is the "
                "Robotiq URCap installed and the gripper activated on the teach pendant?"
            ) from None
        if self.get("STA") != 3:
            self.set("ACT", 1)
            deadline = time.monotonic() + self.config.move_timeout_s
            while self.get("STA") != 3:
                if time.monotonic() > deadline:
                    raise GripperError("the Robotiq gripper did not finish activating")
                self._sleep(0.05)
        self.set("GTO", 1)

    def disconnect(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    def _ask(self, line: str) -> str:
        if self._sock is None:
            raise GripperError("the Robotiq gripper is not connected")
        try:
            self._sock.sendall((line + "\n").encode("ascii"))
            reply = self._sock.recv(1024).decode("ascii", "replace").strip()
        except OSError as exc:
            raise GripperError(f"the Robotiq gripper stopped answering ({exc})") from None
        return reply

    def set(self, var: str, value: int) -> None:
        reply = self._ask(f"SET {var} {int(value)}")
        if reply != "ack":
            raise GripperError(f"Robotiq refused 'SET {var} {value}': answered {reply!r}")

    def get(self, var: str) -> int:
        reply = self._ask(f"GET {var}")
        parts = reply.split()
        if len(parts) != 2 or parts[0] != var:
            raise GripperError(f"Robotiq answered {reply!r} to 'GET {var}'")
        return int(parts[1])

    # ------------------------------------------------------------------ conversions
    def width_to_pos(self, width_m: float) -> int:
        frac = min(max(width_m / self.stroke_m, 0.0), 1.0)
        return round(self.POS_CLOSED - frac * (self.POS_CLOSED - self.POS_OPEN))

    def pos_to_width(self, pos: int) -> float:
        return self.stroke_m * (self.POS_CLOSED - pos) / (self.POS_CLOSED - self.POS_OPEN)

    # ------------------------------------------------------------------ Gripper
    def move(self, width_m: float, speed_m_s: float = 0.1, force_n: float = 35.0) -> float:
        speed = round(min(max(speed_m_s / 0.15, 0.0), 1.0) * 255)  # 2F-85: 20-150 mm/s
        force = round(min(max((force_n - 20.0) / (235.0 - 20.0), 0.0), 1.0) * 255)
        target = self.width_to_pos(width_m)
        self.set("SPE", speed)
        self.set("FOR", force)
        self.set("POS", target)
        deadline = time.monotonic() + self.config.move_timeout_s
        # wait for the request to be taken (PRE) and the motion to end (OBJ != 0)
        while True:
            obj = self.get("OBJ")
            if obj != 0 and self.get("PRE") == target:
                break
            if time.monotonic() > deadline:
                raise GripperError(f"the Robotiq gripper did not reach {width_m * 1000:.0f} mm")
            self._sleep(0.02)
        self._object = obj in (1, 2)
        return self.width()

    def width(self) -> float:
        return self.pos_to_width(self.get("POS"))

    def object_detected(self) -> bool:
        return self._object


class _ToolIO(Protocol):
    def setToolDigitalOut(self, output_id: int, level: bool) -> bool: ...


class ToolIOGripper(Gripper):
    """An open/closed gripper on a tool digital output (rtde_io.RTDEIOInterface)."""

    def __init__(self, config: GripperConfig, io: _ToolIO | None = None,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self.stroke_m = config.stroke_m
        self.io = io  # set by the robot once its RTDE IO interface is connected
        self._sleep = sleep
        self._closed = False

    def move(self, width_m: float, speed_m_s: float = 0.1, force_n: float = 35.0) -> float:
        if self.io is None:
            raise GripperError("the tool-I/O gripper needs the robot's RTDE IO interface")
        close = width_m < self.stroke_m / 2.0
        level = self.config.close_level if close else not self.config.close_level
        if not self.io.setToolDigitalOut(self.config.tool_output, level):
            raise GripperError(f"the robot refused tool digital output {self.config.tool_output}")
        self._sleep(self.config.settle_s)
        self._closed = close
        return self.width()

    def width(self) -> float:
        return 0.0 if self._closed else self.stroke_m


GripperFactory = Callable[[GripperConfig], Gripper]

GRIPPERS: dict[str, GripperFactory] = {
    "robotiq": RobotiqSocketGripper,
    "tool_io": ToolIOGripper,
    "none": lambda config: NoGripper(),
}


def make_gripper(config: GripperConfig) -> Gripper:
    try:
        factory = GRIPPERS[config.kind]
    except KeyError:
        raise GripperError(f"no gripper kind {config.kind!r}; kinds are: "
                           f"{', '.join(sorted(GRIPPERS))}") from None
    return factory(config)


__all__ = ["GRIPPERS", "Gripper", "GripperConfig", "GripperError", "NoGripper",
           "RobotiqSocketGripper", "ToolIOGripper", "make_gripper"]
