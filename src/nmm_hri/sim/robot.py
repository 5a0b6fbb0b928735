"""The simulated UR3e: the Robot interface on top of a SimWorld.

Joint position servos (gravity compensated, torque-limited to the UR3e's joint sizes)
track trajectories generated here: quintic time scaling in joint space (movej) or along a
Cartesian path solved by closed-form IK at 5 mm / 1.5 degree waypoints (movel). A joint
lagging its command by more than ``max_tracking_error_rad`` is a protective stop.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from nmm_hri.api import GRIPPER_MAX_OPENING_M
from nmm_hri.robot.base import (
    Mat4,
    Robot,
    RobotFault,
    RobotState,
    RobotStopped,
    requires_connection,
)
from nmm_hri.robot.kinematics import (
    JOINT_MAX_SPEED_RAD_S,
    cartesian_waypoints,
    fk_tool,
    rotation_angle,
    solve_waypoints,
)
from nmm_hri.sim.world import SimWorld

ROT_WEIGHT_M_PER_RAD = 0.12  # how rotation counts in the path length of a movel
# geoms of the arm proper (sim/scene.py): contact with any object is unplanned
ARM_LINK_GEOMS = frozenset(("g_base", "g_shoulder", "g_upper_arm", "g_upper_arm_joint",
                            "g_forearm", "g_forearm_joint", "g_wrist1", "g_wrist2"))


def _quintic(x: float) -> float:
    x = min(1.0, max(0.0, x))
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def quintic_duration(distance: float, speed: float, accel: float, minimum: float = 0.15
                     ) -> float:
    """Duration so a quintic profile's peak speed (1.875 D/T) and peak acceleration
    (5.77 D/T^2) stay within the limits."""
    if distance <= 0.0:
        return minimum
    return max(minimum, 1.875 * distance / max(speed, 1e-6),
               math.sqrt(5.7735 * distance / max(accel, 1e-6)))


class SimRobot(Robot):
    """A UR3e with a two-finger gripper in a SimWorld."""

    def __init__(self, world: SimWorld, *, max_tracking_error_rad: float = 0.15,
                 contact_check_every: int = 5) -> None:
        super().__init__()
        self.world = world
        self.max_tracking_error_rad = max_tracking_error_rad
        self.contact_check_every = contact_check_every
        self._stop_requested = False
        self._q_cmd = np.array(world.data.qpos[:6])
        self._finger_cmd = float(world.data.ctrl[6])
        # contact bookkeeping, set by the executor per motion
        self.allowed_contacts: frozenset[str] = frozenset()
        self.unplanned_contacts: list[tuple[float, str, str]] = []
        self._steps = 0

    # ------------------------------------------------------------------ lifecycle

    def connect(self) -> None:
        d = self.world.data
        self._q_cmd = np.array(d.qpos[:6])
        # the gripper keeps its last command: re-syncing it to the measured opening would
        # drop the squeeze on a held object (a reconnect must not open the hand)
        self._finger_cmd = float(d.ctrl[6])
        d.ctrl[:6] = self._q_cmd
        d.ctrl[6:8] = self._finger_cmd
        self._stop_requested = False
        super().connect()

    # ------------------------------------------------------------------ state

    def joints(self) -> npt.NDArray[np.float64]:
        return np.array(self.world.data.qpos[:6])

    @property
    def commanded_joints(self) -> npt.NDArray[np.float64]:
        return self._q_cmd.copy()

    def gripper_width(self) -> float:
        d = self.world.data
        return float(d.qpos[6] + d.qpos[7])

    def state(self) -> RobotState:
        return RobotState(
            joints_rad=tuple(float(v) for v in self.world.data.qpos[:6]),
            T_base_tool=self.world.tcp_pose(),
            gripper_width_m=self.gripper_width(),
            holding=self.world.held_object(),
            contacts=frozenset(self.world.robot_object_contacts()),
            t=self.world.time,
        )

    def stop(self) -> None:
        self._stop_requested = True

    def clear_stop(self) -> None:
        self._stop_requested = False

    # ------------------------------------------------------------------ stepping

    def _step(self) -> None:
        if self._stop_requested:
            self._halt()
            raise RobotStopped("stopped on request: the arm is holding still")
        d = self.world.data
        d.ctrl[:6] = self._q_cmd
        d.ctrl[6] = d.ctrl[7] = self._finger_cmd
        self.world.step(1)
        self._steps += 1
        if self._steps % self.contact_check_every == 0:
            self._check()

    def _check(self) -> None:
        q = self.world.data.qpos[:6]
        err = np.abs(q - self._q_cmd)
        j = int(np.argmax(err))
        if err[j] > self.max_tracking_error_rad:
            self._halt()
            raise RobotFault(f"protective stop: joint {j + 1} was blocked "
                             f"({math.degrees(err[j]):.0f} degrees behind its command), the "
                             "arm probably hit something")
        held = None
        for geom, obj in self.world.robot_object_contacts():
            # only the gripper may touch a step's targets; the arm links touch nothing
            if obj in self.allowed_contacts and geom not in ARM_LINK_GEOMS:
                continue
            if held is None:
                held = self.world.held_object() or ""
            if obj == held:
                continue
            self.unplanned_contacts.append((self.world.time, geom, obj))

    def _halt(self) -> None:
        """Freeze the command where the arm is (a UR stop: decelerate and hold)."""
        d = self.world.data
        self._q_cmd = np.array(d.qpos[:6])
        d.ctrl[:6] = self._q_cmd
        for _ in range(25):
            self.world.step(1)
        self._stop_requested = False

    def _track(self, times: npt.NDArray[np.float64], qs: npt.NDArray[np.float64]) -> None:
        """Follow q(t) given at sample times (relative), then settle on the last sample."""
        dt = self.world.timestep
        t0 = self.world.time
        total = float(times[-1])
        n = max(1, math.ceil(total / dt))
        for k in range(1, n + 1):
            t = min(total, k * dt)
            i = int(np.searchsorted(times, t, side="right")) - 1
            i = min(max(i, 0), len(times) - 2) if len(times) > 1 else 0
            if len(times) == 1:
                self._q_cmd = qs[0].copy()
            else:
                span = times[i + 1] - times[i]
                a = 0.0 if span <= 0 else (t - times[i]) / span
                self._q_cmd = (1 - a) * qs[i] + a * qs[i + 1]
            self._step()
        self._q_cmd = qs[-1].copy()
        for _ in range(int(0.4 / dt)):
            if float(np.max(np.abs(self.world.data.qpos[:6] - self._q_cmd))) < 0.002 and \
                    float(np.max(np.abs(self.world.data.qvel[:6]))) < 0.02:
                break
            self._step()
        del t0

    # ------------------------------------------------------------------ motion

    @requires_connection
    def move_joints(self, q: Sequence[float], speed: float = 1.0, accel: float = 1.4) -> None:
        goal = np.asarray(q, dtype=float)
        if goal.shape != (6,) or not np.all(np.isfinite(goal)):
            raise RobotFault(f"move_joints needs 6 finite joint angles, got {q!r}")
        if np.any(np.abs(goal) > 2 * math.pi):
            raise RobotFault("move_joints: a joint target is beyond +-360 degrees")
        start = self._q_cmd.copy()
        delta = np.abs(goal - start)
        speeds = np.minimum(speed, np.asarray(JOINT_MAX_SPEED_RAD_S))
        T = max(quintic_duration(float(delta[j]), float(speeds[j]), accel) for j in range(6))
        n = max(2, math.ceil(T / 0.01) + 1)
        times = np.linspace(0.0, T, n)
        s = np.array([_quintic(t / T) for t in times])
        qs = start + s[:, None] * (goal - start)
        self._track(times, qs)

    @requires_connection
    def move_pose(self, T_base_tool: Mat4, speed: float = 0.1, accel: float = 0.5) -> None:
        self.move_path([T_base_tool], speed=speed, accel=accel)

    @requires_connection
    def move_path(self, poses: Sequence[Mat4], speed: float = 0.1, accel: float = 0.5) -> None:
        start_q = self._q_cmd.copy()
        T_start = fk_tool(start_q)
        waypoints = cartesian_waypoints(T_start, poses)
        qs, reason = solve_waypoints(waypoints, start_q)
        if qs is None:
            raise RobotFault(f"cannot move there: {reason}")
        lengths = [0.0]
        for a, b in itertools.pairwise(waypoints):
            lengths.append(lengths[-1] + float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
                           + ROT_WEIGHT_M_PER_RAD * rotation_angle(a[:3, :3], b[:3, :3]))
        total = lengths[-1]
        # joint speed limits also bound the duration
        joint_travel = np.sum(np.abs(np.diff(qs, axis=0)), axis=0)
        T = quintic_duration(total, speed, accel)
        for j in range(6):
            T = max(T, 1.875 * float(joint_travel[j]) / JOINT_MAX_SPEED_RAD_S[j] * 1.5)
        n = max(2, math.ceil(T / 0.01) + 1)
        times = np.linspace(0.0, T, n)
        s = np.array([_quintic(t / T) for t in times]) * total
        lens = np.asarray(lengths)
        q_t = np.empty((n, 6))
        for j in range(6):
            q_t[:, j] = np.interp(s, lens, qs[:, j])
        self._track(times, q_t)

    @requires_connection
    def set_gripper(self, width_m: float, speed: float = 0.1, force_n: float = 35.0) -> float:
        """Fingers move symmetrically at `speed` (width change per second; 0.1 m/s keeps the
        pads from tunnelling through 6 mm walls) until they reach width_m or stall."""
        target = float(np.clip(width_m, 0.0, GRIPPER_MAX_OPENING_M)) / 2.0
        dt = self.world.timestep
        now = float(self.world.data.qpos[6])
        # start the ramp from where the fingers are (after a squeeze the command is inside
        # the object)
        self._finger_cmd = max(self._finger_cmd, now) if target > now else min(
            self._finger_cmd, now)
        rate = max(speed, 1e-3) / 2.0 * dt
        still = 0
        max_steps = int((abs(target - self._finger_cmd) / (rate / dt) + 1.0) / dt)
        d = self.world.data
        for _ in range(max_steps):
            if abs(self._finger_cmd - target) > rate:
                self._finger_cmd += math.copysign(rate, target - self._finger_cmd)
            else:
                self._finger_cmd = target
            self._step()
            moving = abs(float(d.qvel[6])) + abs(float(d.qvel[7])) > 2e-3
            if self._finger_cmd == target:
                still = 0 if moving else still + 1
                if still > 25:
                    break
            elif not moving and abs(float(d.qpos[6]) - self._finger_cmd) > 0.004:
                # stalled on an object: stop advancing the command past the contact
                still += 1
                if still > 25:
                    break
        return self.gripper_width()

    @requires_connection
    def wait(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds / self.world.timestep))):
            self._step()


__all__ = ["SimRobot", "cartesian_waypoints", "quintic_duration", "solve_waypoints"]
