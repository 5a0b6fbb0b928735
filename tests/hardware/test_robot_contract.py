"""The Robot contract, run over the simulated UR3e and the RTDE driver on a faked ur_rtde."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from nmm_hri.robot.base import NotConnectedError, Robot, RobotFault, RobotStopped
from nmm_hri.robot.grippers import GripperConfig, RobotiqSocketGripper
from nmm_hri.robot.kinematics import Q_HOME, fk_tool
from nmm_hri.robot.ur_rtde import URConfig, URRTDERobot

from .fakes import FakeRobotiqSocket, FakeURController, fake_rtde

Q_A = np.array(Q_HOME) + np.array([0.25, 0.1, -0.15, 0.1, 0.1, 0.2])


def _rtde_robot() -> URRTDERobot:
    controller = FakeURController(time_scale=4.0)
    sock = FakeRobotiqSocket()
    gripper = RobotiqSocketGripper(GripperConfig(), socket_factory=lambda a, t: sock,
                                   sleep=lambda s: None)
    return URRTDERobot(URConfig(host="10.0.0.2", watchdog_hz=20.0), gripper=gripper,
                       rtde=fake_rtde(controller))


def _sim_robot() -> Robot:
    pytest.importorskip("mujoco")
    from nmm_hri.sim.robot import SimRobot
    from nmm_hri.sim.world import SimWorld

    return SimRobot(SimWorld("default"))


@pytest.fixture(params=["sim", "rtde-fake"])
def robot(request: pytest.FixtureRequest) -> Iterator[Robot]:
    r = _sim_robot() if request.param == "sim" else _rtde_robot()
    yield r
    if r.connected:
        r.disconnect()


def test_needs_connect_first(robot: Robot) -> None:
    with pytest.raises(NotConnectedError):
        robot.move_joints(Q_A)


def test_state_has_the_documented_shapes(robot: Robot) -> None:
    with robot:
        s = robot.state()
        assert len(s.joints_rad) == 6
        assert np.asarray(s.T_base_tool).shape == (4, 4)
        np.testing.assert_allclose(s.T_base_tool, fk_tool(s.joints_rad), atol=2e-3)
        assert 0.0 <= s.gripper_width_m <= 0.0851


def test_move_joints_reaches_the_target(robot: Robot) -> None:
    with robot:
        robot.move_joints(Q_A, speed=1.0)
        np.testing.assert_allclose(robot.state().joints_rad, Q_A, atol=0.02)


def test_move_pose_reaches_a_reachable_pose(robot: Robot) -> None:
    with robot:
        T = fk_tool(Q_HOME).copy()
        T[:3, 3] += [0.03, -0.02, -0.04]
        robot.move_pose(T, speed=0.1)
        np.testing.assert_allclose(robot.state().T_base_tool[:3, 3], T[:3, 3], atol=4e-3)


def test_move_path_ends_at_the_last_pose(robot: Robot) -> None:
    with robot:
        T0 = fk_tool(Q_HOME)
        poses = []
        for dz in (-0.02, -0.04):
            T = T0.copy()
            T[2, 3] += dz
            poses.append(T)
        robot.move_path(poses, speed=0.1)
        np.testing.assert_allclose(robot.state().T_base_tool[:3, 3], poses[-1][:3, 3], atol=4e-3)


def test_bad_joint_targets_are_refused(robot: Robot) -> None:
    with robot:
        with pytest.raises(RobotFault):
            robot.move_joints([0.0] * 5)
        with pytest.raises(RobotFault):
            robot.move_joints([float("nan")] * 6)


def test_stop_from_another_thread_halts_the_move(robot: Robot) -> None:
    with robot:
        far = np.array(Q_HOME) + np.array([1.2, 0.0, 0.0, 0.0, 0.0, 0.0])
        timer = threading.Timer(0.05, robot.stop)
        timer.start()
        with pytest.raises(RobotStopped):
            robot.move_joints(far, speed=0.3)
        timer.join()
        q1 = np.array(robot.state().joints_rad)
        assert abs(q1[0] - far[0]) > 0.1  # it did not finish the move
        time.sleep(0.05)
        np.testing.assert_allclose(robot.state().joints_rad, q1, atol=5e-3)  # and holds still
        robot.move_joints(Q_HOME)  # and accepts the next command


def test_gripper_opens_and_closes(robot: Robot) -> None:
    with robot:
        assert robot.set_gripper(0.06) == pytest.approx(0.06, abs=0.004)
        assert robot.set_gripper(0.0) <= 0.004


def test_every_registered_robot_is_under_this_contract() -> None:
    """The composition root's robot registry offers only kinds this contract covers."""
    from nmm_hri.system import ROBOTS, make_robot

    covered = {"sim": "sim", "ur": "rtde-fake"}  # registry name -> the fixture's param
    assert set(ROBOTS) == set(covered), "a new robot kind: add it to the robot fixture"
    assert isinstance(make_robot("ur:10.0.0.2"), URRTDERobot)  # nothing connects yet
