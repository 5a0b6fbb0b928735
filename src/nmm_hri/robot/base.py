"""A hardware-shaped robot interface: the simulated UR3e implements it, a real UR3e over
RTDE will too.

Units: joints in radians, joint speed rad/s, joint acceleration rad/s^2; tool speed m/s,
tool acceleration m/s^2; gripper width in metres. Poses are 4x4 ``T_base_tool`` (the
gripper's TCP in the base frame).
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from nmm_hri.device import Device
from nmm_hri.errors import RobotError
from nmm_hri.messages import Floats
from nmm_hri.robot.kinematics import Q_HOME, IKResult, fk_tool, ik_tool

Mat4 = npt.NDArray[np.float64]
F = TypeVar("F", bound=Callable[..., Any])


class RobotStopped(RobotError):
    """stop() was called: the arm halted and the motion was abandoned."""


class RobotFault(RobotError):
    """A protective stop: the arm was blocked, a limit was hit, or a pose is unreachable."""


class NotConnectedError(RobotError):
    """The robot was used before connect()."""


@dataclass(frozen=True)
class RobotState:
    """A snapshot of the robot.

    joints_rad: (6,) joint angles; T_base_tool: (4, 4) TCP pose; gripper_width_m: the
    distance between the finger pads; holding: id of the object held (None when empty);
    contacts: (robot part, object id) pairs touching now.
    """

    joints_rad: tuple[float, ...]
    T_base_tool: Mat4
    gripper_width_m: float
    holding: str | None = None
    contacts: frozenset[tuple[str, str]] = field(default_factory=frozenset)
    t: float = 0.0


def requires_connection(fn: F) -> F:
    @functools.wraps(fn)
    def wrapper(self: Robot, *args: Any, **kwargs: Any) -> Any:
        if not self.connected:
            raise NotConnectedError(f"{type(self).__name__}.{fn.__name__}() needs connect() "
                                    "first (or use the robot as a context manager)")
        return fn(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]


class Robot(Device, abc.ABC):
    """connect, act, read state, disconnect. Use as a context manager."""

    home_joints: tuple[float, ...] = Q_HOME
    # the objects the running primitive is meant to touch (the executor sets it before each
    # one); a robot that watches its contacts (the simulated arm) flags any other
    allowed_contacts: frozenset[str] = frozenset()


    # kinematics (shared by every UR3e)
    def forward_kinematics(self, q: Floats) -> Mat4:
        return fk_tool(q)

    def inverse_kinematics(self, T_base_tool: Mat4, q_ref: Floats | None = None,
                           keep_configuration: bool = False) -> IKResult:
        """The solution nearest q_ref (default: the current joints) that is within the joint
        limits and away from the wrist singularity (in q_ref's own arm configuration first,
        with keep_configuration, as joint moves do)."""
        ref = q_ref if q_ref is not None else self.state().joints_rad
        return ik_tool(T_base_tool, ref, keep_configuration=keep_configuration)

    # motion
    @abc.abstractmethod
    def move_joints(self, q: Sequence[float], speed: float = 1.0, accel: float = 1.4) -> None:
        """Joint-space move (UR movej). speed rad/s, accel rad/s^2. Blocks until done;
        raises RobotStopped or RobotFault."""

    @abc.abstractmethod
    def move_pose(self, T_base_tool: Mat4, speed: float = 0.1, accel: float = 0.5) -> None:
        """Straight-line tool move (UR movel). speed m/s, accel m/s^2."""

    @abc.abstractmethod
    def move_path(self, poses: Sequence[Mat4], speed: float = 0.1, accel: float = 0.5) -> None:
        """Tool move through a sequence of poses (blended straight segments)."""

    @abc.abstractmethod
    def set_gripper(self, width_m: float, speed: float = 0.1, force_n: float = 35.0) -> float:
        """Move the fingers to width_m (stopping on contact); returns the width reached."""

    def open_gripper(self, width_m: float | None = None) -> float:
        from nmm_hri.api import GRIPPER_MAX_OPENING_M

        return self.set_gripper(GRIPPER_MAX_OPENING_M if width_m is None else width_m)

    def close_gripper(self, force_n: float = 35.0) -> float:
        return self.set_gripper(0.0, force_n=force_n)

    @abc.abstractmethod
    def wait(self, seconds: float) -> None:
        """Hold still for `seconds`."""

    @abc.abstractmethod
    def state(self) -> RobotState: ...

    @abc.abstractmethod
    def stop(self) -> None:
        """Halt at once (safe to call from another thread or a callback)."""

    def clear_stop(self) -> None:
        """Forget a stop() that came while idle, so the next program is not aborted by it
        (the executor calls it when a program starts); nothing to forget by default."""

    def move_home(self, speed: float = 1.0) -> None:
        self.move_joints(self.home_joints, speed=speed)
