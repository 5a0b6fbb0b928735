"""The verifier with the simulator checks, and the executor's safety behaviour."""

from __future__ import annotations

import pytest

from nmm_hri.execute.executor import Executor
from nmm_hri.messages import ActionProgram, ExecutionStatus, SkillCall, Verdict
from nmm_hri.sim.checks import sim_checks
from nmm_hri.sim.robot import SimRobot
from nmm_hri.sim.scene import PlacedObject, SceneSpec
from nmm_hri.sim.world import SimWorld
from nmm_hri.verify import Verifier


def program(*steps: tuple[str, dict[str, object]]) -> ActionProgram:
    return ActionProgram(tuple(SkillCall(s, tuple(a.items())) for s, a in steps))


def test_rejects_an_unreachable_pose() -> None:
    w = SimWorld(SceneSpec((PlacedObject("plate", "plate", "white", 0.21, 0.03),
                            PlacedObject("cup_red", "cup", "red", 0.35, -0.15))))
    # pushing a plate 21 cm out towards the user needs the gripper 9 cm from the base
    prog = program(("push", {"object": "plate", "direction": "toward_user", "distance_m": 0.08}))
    report, verified = Verifier(extra_checks=sim_checks(w)).verify(prog, w.scene_state())
    assert verified is None and report.verdict is Verdict.REJECTED
    assert any(f.check == "reachability" for f in report.failures)
    assert "reach" in report.reason


def test_rejects_a_path_through_another_object() -> None:
    objs = (PlacedObject("cup_red", "cup", "red", 0.30, 0.0),
            PlacedObject("bottle", "bottle", "orange", 0.30, 0.07),
            PlacedObject("plate", "plate", "white", 0.2, -0.25))
    w = SimWorld(SceneSpec(objs))
    report, verified = Verifier(extra_checks=sim_checks(w)).verify(
        program(("pick", {"object": "cup_red"})), w.scene_state())
    assert verified is None
    assert any(f.check == "clearance" and "bottle" in f.reason for f in report.failures)


def test_executor_takes_only_verified_programs() -> None:
    w = SimWorld("default")
    with pytest.raises(TypeError):
        Executor(SimRobot(w), w).run(program(("home", {})), w.scene_state())  # type: ignore[arg-type]


def test_stop_halts_at_once() -> None:
    w = SimWorld("default")
    scene = w.scene_state()
    _, verified = Verifier(extra_checks=sim_checks(w)).verify(
        program(("pick", {"object": "cup_red"}), ("place", {"target": "plate"})), scene)
    assert verified is not None
    robot = SimRobot(w)
    ex = Executor(robot, w)
    t_stop = w.time + 1.0
    w.add_step_hook(lambda world: ex.stop() if world.time >= t_stop else None)
    result = ex.run(verified, scene)
    assert result.status is ExecutionStatus.STOPPED
    assert "stop" in result.message
    assert abs(w.time - t_stop) < 0.2
    q = w.data.qpos[:6].copy()
    w.advance(0.5)
    assert abs(w.data.qpos[:6] - q).max() < 0.01  # holding still


def test_a_robot_fault_ends_the_program_stopped() -> None:
    w = SimWorld("default")
    scene = w.scene_state()
    _, verified = Verifier().verify(program(("pick", {"object": "cup_red"})), scene)
    assert verified is not None
    robot = SimRobot(w, max_tracking_error_rad=1e-6)  # any lag counts as being blocked
    result = Executor(robot, w).run(verified, scene)
    assert result.status is ExecutionStatus.STOPPED
    assert "protective stop" in result.message
