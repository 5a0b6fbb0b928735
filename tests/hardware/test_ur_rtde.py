"""URRTDERobot against a faked ur_rtde: faults, limits, blends, grippers, the twin check."""

from __future__ import annotations

import time

import numpy as np
import pytest

from nmm_hri.execute.twin import TwinCheck, TwinRefused, run_with_twin_check
from nmm_hri.messages import ExecutionResult, ExecutionStatus, SceneObject, SceneState
from nmm_hri.robot.base import RobotFault, RobotStopped
from nmm_hri.robot.grippers import (
    GripperConfig,
    GripperError,
    RobotiqSocketGripper,
    ToolIOGripper,
    make_gripper,
)
from nmm_hri.robot.kinematics import Q_HOME, fk_tool
from nmm_hri.robot.ur_rtde import (
    RobotDisconnected,
    URConfig,
    URRTDERobot,
    matrix_to_rotvec,
    pose_to_ur,
    rotvec_to_matrix,
    ur_to_pose,
)

from .fakes import FakeRobotiqSocket, FakeURController, fake_rtde

FAR = np.array(Q_HOME) + np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def make(controller: FakeURController | None = None, sock: FakeRobotiqSocket | None = None,
         **config: object) -> tuple[URRTDERobot, FakeURController, FakeRobotiqSocket]:
    c = controller or FakeURController()
    s = sock or FakeRobotiqSocket()
    g = RobotiqSocketGripper(GripperConfig(), socket_factory=lambda a, t: s,
                             sleep=lambda x: None)
    cfg = URConfig(**{"watchdog_hz": 0.0, **config})  # type: ignore[arg-type]
    return URRTDERobot(cfg, gripper=g, rtde=fake_rtde(c)), c, s


def test_rotvec_round_trip_including_near_pi() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        rv = rng.normal(size=3)
        rv *= rng.uniform(0, np.pi - 1e-3) / np.linalg.norm(rv)
        np.testing.assert_allclose(matrix_to_rotvec(rotvec_to_matrix(rv)), rv, atol=1e-7)
    R = rotvec_to_matrix([np.pi, 0, 0])
    np.testing.assert_allclose(rotvec_to_matrix(matrix_to_rotvec(R)), R, atol=1e-9)
    T = fk_tool(Q_HOME)
    np.testing.assert_allclose(ur_to_pose(pose_to_ur(T)), T, atol=1e-9)


def test_connect_failure_says_what_to_check() -> None:
    robot, c, _ = make(FakeURController(refuse_connect=True))
    with pytest.raises(RobotDisconnected, match="could not connect to the UR arm at"):
        robot.connect()
    assert not robot.connected


def test_tcp_is_set_and_limits_clip_what_is_sent() -> None:
    robot, c, _ = make(max_joint_speed_rad_s=0.5, max_tool_speed_m_s=0.05)
    with robot:
        assert c.tcp_offset[2] == pytest.approx(robot.config.tcp_offset_m)
        robot.move_joints(np.array(Q_HOME) + 0.05, speed=3.0, accel=9.0)
        assert robot.last_command["speed"] == 0.5
        assert robot.last_command["accel"] == robot.config.max_joint_accel_rad_s2
        T = fk_tool(robot.state().joints_rad)
        T[2, 3] -= 0.01
        robot.move_pose(T, speed=1.0)
        assert c.log[-1][0] == "moveL" and c.log[-1][2] == 0.05


def test_path_blends_shrink_on_short_segments_and_end_at_zero() -> None:
    robot, c, _ = make(blend_radius_m=0.02)
    with robot:
        T0 = fk_tool(Q_HOME)
        poses = []
        for dz in (-0.05, -0.06, -0.11):
            T = T0.copy()
            T[2, 3] += dz
            poses.append(T)
        robot.move_path(poses, speed=0.2)
        path = c.log[-1][1]
        blends = [p[8] for p in path]
        assert blends[-1] == 0.0
        assert blends[0] == pytest.approx(0.45 * 0.01)  # the 1 cm segment limits it
        assert all(b <= 0.02 for b in blends)


def test_protective_stop_mid_move_aborts_and_reports() -> None:
    robot, c, _ = make(FakeURController(time_scale=1.0))
    with robot:
        c.inject("pstop", after_s=0.05)
        with pytest.raises(RobotFault, match="protective stop"):
            robot.move_joints(FAR, speed=1.0)
        assert "protective stop" in (robot.last_fault or "")
        assert any(entry[0] == "stopJ" for entry in c.log)
        with pytest.raises(RobotFault, match="refused: protective stop"):
            robot.move_joints(Q_HOME)  # nothing moves until it is cleared


def test_emergency_stop_mid_move_aborts() -> None:
    robot, c, _ = make(FakeURController(time_scale=1.0))
    with robot:
        c.inject("estop", after_s=0.05)
        with pytest.raises(RobotFault, match="emergency stop"):
            robot.move_joints(FAR, speed=1.0)


def test_lost_connection_mid_move_aborts_and_reports() -> None:
    robot, c, _ = make(FakeURController(time_scale=1.0))
    with robot:
        c.inject("drop", after_s=0.05)
        with pytest.raises(RobotDisconnected, match="lost the connection"):
            robot.move_pose(fk_tool(FAR), speed=0.05)
        # it gave up mid-move (the fake froze the arm when the link dropped), not at the end
        assert c.motion is None and float(np.max(np.abs(c.q - FAR))) > 0.5


def test_reduced_safety_mode_still_moves_but_safeguard_stop_does_not() -> None:
    robot, c, _ = make()
    with robot:
        c.safety_mode = 2
        robot.move_joints(np.array(Q_HOME) + 0.02)
        c.safety_mode = 5
        with pytest.raises(RobotFault, match="safeguard stop"):
            robot.move_joints(Q_HOME)


def test_stop_requested_before_a_move_consumes_once() -> None:
    robot, _, _ = make()
    with robot:
        robot.stop()
        with pytest.raises(RobotStopped):
            robot.move_joints(Q_HOME)
        robot.move_joints(Q_HOME)


def test_watchdog_is_enabled_and_kicked_while_connected() -> None:
    robot, c, _ = make(watchdog_hz=50.0)
    with robot:
        time.sleep(0.1)
    assert c.watchdog_hz == 50.0 and c.watchdog_kicks >= 3


def test_timeout_halts_the_arm() -> None:
    robot, c, _ = make(FakeURController(time_scale=0.1), move_timeout_s=0.1)
    with robot, pytest.raises(RobotFault, match="did not finish"):
        robot.move_joints(FAR, speed=1.0)
    assert any(e[0] == "stopJ" for e in c.log)


def test_robotiq_protocol_and_object_detection() -> None:
    scene = SceneState((SceneObject("cup", "cup", "red", (0.0, 0.0, 0.0), 0.09, 0.07),))
    sock = FakeRobotiqSocket(object_at_pos=170)
    robot, c, _ = make(sock=sock)
    with robot:
        assert "SET ACT 1" in sock.sent and "SET GTO 1" in sock.sent
        p = robot.state().T_base_tool[:3, 3]
        robot.scene = SceneState((SceneObject("cup", "cup", "red", tuple(p), 0.09, 0.07),))
        width = robot.set_gripper(0.0)
        assert width == pytest.approx(0.085 * (255 - 170) / 255, abs=1e-6)
        assert robot.state().holding == "cup"
        robot.set_gripper(0.085)
        assert robot.state().holding is None
    assert sock.closed
    del scene


def test_robotiq_without_server_says_install_the_urcap() -> None:
    def refuse(address: tuple[str, int], timeout: float) -> FakeRobotiqSocket:
        raise ConnectionRefusedError(111, "Connection refused")

    g = RobotiqSocketGripper(GripperConfig(host="10.0.0.2"), socket_factory=refuse)
    with pytest.raises(GripperError, match="URCap"):
        g.connect()


def test_tool_io_gripper_sets_the_output() -> None:
    c = FakeURController()
    g = make_gripper(GripperConfig(kind="tool_io", tool_output=1, settle_s=0.0))
    assert isinstance(g, ToolIOGripper)
    robot = URRTDERobot(URConfig(watchdog_hz=0.0, gripper=GripperConfig(kind="tool_io",
                                                                        tool_output=1,
                                                                        settle_s=0.0)),
                        rtde=fake_rtde(c))
    with robot:
        assert robot.set_gripper(0.0) == 0.0 and c.tool_outputs[1] is True
        assert robot.set_gripper(0.08) == pytest.approx(0.085) and c.tool_outputs[1] is False


def test_unknown_gripper_kind_lists_the_kinds() -> None:
    with pytest.raises(GripperError, match="kinds are: none, robotiq, tool_io"):
        make_gripper(GripperConfig(kind="magnet"))


def _verified() -> object:
    from nmm_hri.messages import ActionProgram, SkillCall
    from nmm_hri.verify import Verifier

    scene = SceneState(())
    report, verified = Verifier().verify(ActionProgram((SkillCall("home"),)), scene)
    assert verified is not None, report.reason
    return verified


def test_twin_refusal_means_the_real_arm_does_not_move() -> None:
    robot, c, _ = make()
    ran: list[str] = []

    def runner(r: object, v: object, s: SceneState) -> ExecutionResult:
        ran.append(type(r).__name__)
        return ExecutionResult(ExecutionStatus.SUCCEEDED, ())

    def bad_twin(v: object, q: object, s: SceneState, runner: object) -> TwinCheck:
        return TwinCheck(False, "in the simulated twin the arm (forearm) touched bowl_green")

    with robot:
        moves_before = len(c.log)
        with pytest.raises(TwinRefused, match="touched bowl_green"):
            run_with_twin_check(robot, _verified(), SceneState(()), runner=runner,  # type: ignore[arg-type]
                                twin=bad_twin)
        assert ran == [] and len(c.log) == moves_before
        good = run_with_twin_check(
            robot, _verified(), SceneState(()), runner=runner,  # type: ignore[arg-type]
            twin=lambda v, q, s, runner: TwinCheck(True, "ok"))
        assert good.status is ExecutionStatus.SUCCEEDED and ran == ["URRTDERobot"]
