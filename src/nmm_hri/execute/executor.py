"""The executor: runs a VerifiedProgram (and nothing else) on a Robot.

Each step runs the very plan that was verified (VerifiedProgram.plan). Before each step the
scene (refreshed from the scene source between steps) and the gripper's pose are compared
with what that plan was made from; if an object moved beyond a tolerance, or a step left the
world otherwise than planned, the rest of the program goes back to the verifier through
verify_again (the function the composition root gives: the runtime's own verifier) and runs
only if it passes again. The executor holds no verifier of its own. Without verify_again, or
for a program that carries no plans, each step is planned from the current scene. Each step
is executed primitive by primitive and its immediate outcome checked (a pick must end with
the object in the gripper). Any robot fault or a stop() ends the program with status
STOPPED, leaving the arm holding still.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import RobotError
from nmm_hri.messages import (
    ActionProgram,
    ExecutionResult,
    ExecutionStatus,
    SceneState,
    StepOutcome,
    VerificationReport,
)
from nmm_hri.motion.plans import scene_moved, tool_moved
from nmm_hri.motion.skills import (
    Grip,
    Held,
    Move,
    PlanState,
    Primitive,
    SkillPlan,
    SkillPlanningError,
    grasp_tcp_height,
    plan_skill,
)
from nmm_hri.robot.base import Robot, RobotFault, RobotStopped
from nmm_hri.robot.kinematics import fk_tool
from nmm_hri.verify.verified import VerifiedProgram


def joint_speed_for_tool_speed(q0: npt.ArrayLike, q1: npt.ArrayLike,
                               tool_speed_m_s: float, samples: int = 16) -> float:
    """The joint speed (rad/s of the joint that moves most) that keeps the tool centre at
    most tool_speed_m_s all along the joint-space move q0 -> q1."""
    a, b = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    lead = float(np.max(np.abs(b - a)))
    if lead < 1e-9:
        return math.inf
    points = [fk_tool(a + s * (b - a))[:3, 3] for s in np.linspace(0.0, 1.0, samples + 1)]
    worst = max(float(np.linalg.norm(q - p)) for p, q in itertools.pairwise(points))
    metres_per_rad = worst * samples / lead
    return tool_speed_m_s / max(metres_per_rad, 1e-9)


class SceneSource(Protocol):
    def scene_state(self, holding: str | None = None) -> SceneState: ...


StepCallback = Callable[[int, SkillPlan], None]
# the verifier's verify(program, scene): the rest of a program, checked again mid-run
VerifyAgain = Callable[[ActionProgram, SceneState],
                       tuple[VerificationReport, VerifiedProgram | None]]


class Executor:
    """Executor(robot, world).run(verified, scene) -> ExecutionResult.

    world: anything with scene_state() (the SimWorld, or perception on a real robot); it
    refreshes object positions between steps. on_step(i, plan) is called before step i.
    """

    def __init__(self, robot: Robot, world: SceneSource | None = None, *,
                 on_step: StepCallback | None = None, joint_speed_rad_s: float = 1.2,
                 verify_again: VerifyAgain | None = None) -> None:
        self.robot = robot
        self.world = world
        self.on_step = on_step
        self.joint_speed_rad_s = joint_speed_rad_s
        self.verify_again = verify_again
        self._stop = threading.Event()
        self.held: Held | None = None
        self.plans: list[SkillPlan] = []
        # of the last run: when (time.perf_counter()) the robot got its first motion
        # command, and why steps were planned again (empty: all ran as verified)
        self.first_motion_t: float | None = None
        self.replans: list[str] = []
        self.running = False  # inside run(): a verified program is executing (monitors read it)

    def stop(self) -> None:
        """Halt at once: the robot stops and the running program ends STOPPED."""
        self._stop.set()
        self.robot.stop()

    def run(self, verified: VerifiedProgram, scene: SceneState) -> ExecutionResult:
        self.running = True
        try:
            return self._run(verified, scene)
        finally:
            self.running = False

    def _run(self, verified: VerifiedProgram, scene: SceneState) -> ExecutionResult:
        if not isinstance(verified, VerifiedProgram) or not verified.intact():
            raise TypeError("Executor.run takes only a VerifiedProgram (from the Verifier)")
        self._stop.clear()
        self.robot.clear_stop()  # a STOP pressed while idle must not abort the next command
        outcomes: list[StepOutcome] = []
        connected_here = False
        if not self.robot.connected:
            self.robot.connect()
            connected_here = True
        state = self._initial_state(scene)
        self.first_motion_t, self.replans = None, []
        steps = verified.program.steps
        entry = verified.plan
        # verified[j] is the plan of step offset + j; it was made from expected / expected_T
        plans = list(entry.plans) if entry is not None and entry.plans is not None \
            and len(entry.plans) == len(steps) else None
        offset = 0
        expected = entry.scene if entry is not None else None
        expected_T = fk_tool(np.asarray(entry.q0)) if entry is not None and \
            entry.q0 is not None else None
        succeeded = False
        try:
            for i, call in enumerate(steps):
                t0 = time.perf_counter()
                if self._stop.is_set():
                    return self._stopped(outcomes, i, call.skill, "stopped before this step")
                if i > 0 and self.world is not None:
                    fresh = self.world.scene_state(holding=state.held.obj.id
                                                   if state.held else None)
                    state = PlanState(fresh, state.held)
                T_now = self.robot.state().T_base_tool
                plan: SkillPlan | None = None
                why = "no verified plan was given"
                if plans is not None and expected is not None:
                    why = self._drift(expected, expected_T, state, T_now)
                    if not why:
                        plan = plans[i - offset]
                if plan is None and self.verify_again is not None:
                    # plan the rest again from here; it moves only if it verifies again
                    self.replans.append(f"step {i + 1}: {why}")
                    rest = ActionProgram(steps[i:], source=verified.program.source)
                    now = SceneState(state.scene.objects,
                                     state.held.obj.id if state.held else None)
                    report, again = self.verify_again(rest, now)
                    entry = again.plan if again is not None else None
                    if again is None or entry is None or entry.plans is None:
                        reason = report.reason if again is None else "it could not be planned"
                        outcomes.append(StepOutcome(i, call.skill, False, reason,
                                                    time.perf_counter() - t0))
                        return ExecutionResult(
                            ExecutionStatus.FAILED, tuple(outcomes),
                            f"step {i + 1} ({call.skill}) not run: the scene changed since "
                            f"verification ({why}) and the rest of the program does not "
                            f"verify again: {reason}")
                    plans, offset = list(entry.plans), i
                    plan = plans[0]
                if plan is None:  # nothing to check again with: plan from the scene as it is now
                    try:
                        plan = plan_skill(call, state, T_now)
                    except SkillPlanningError as exc:
                        outcomes.append(StepOutcome(i, call.skill, False, str(exc),
                                                    time.perf_counter() - t0))
                        return ExecutionResult(ExecutionStatus.FAILED, tuple(outcomes),
                                               f"step {i + 1} ({call.skill}) could not be "
                                               f"planned: {exc}")
                self.plans.append(plan)
                if self.on_step:
                    self.on_step(i, plan)
                try:
                    for prim in plan.primitives:
                        self._run_primitive(prim)
                except RobotStopped as exc:
                    return self._stopped(outcomes, i, call.skill, str(exc), t0)
                except RobotError as exc:
                    self._safe_halt()
                    outcomes.append(StepOutcome(i, call.skill, False, str(exc),
                                                time.perf_counter() - t0))
                    return ExecutionResult(ExecutionStatus.STOPPED, tuple(outcomes),
                                           f"step {i + 1} ({call.skill}) stopped by a robot "
                                           f"fault: {exc}")
                ok, message = self._check_step(plan)
                outcomes.append(StepOutcome(i, call.skill, ok, message,
                                            time.perf_counter() - t0))
                if not ok:
                    return ExecutionResult(ExecutionStatus.FAILED, tuple(outcomes),
                                           f"step {i + 1} ({call.skill}) failed: {message}")
                state = plan.after
                self.held = state.held
                expected = plan.after.scene
                moves = [p for p in plan.primitives if isinstance(p, Move)]
                if moves:
                    expected_T = moves[-1].poses[-1]
            succeeded = True
            return ExecutionResult(ExecutionStatus.SUCCEEDED, tuple(outcomes),
                                   f"all {len(outcomes)} steps done")
        finally:
            if not succeeded:
                self._resync_held(state.scene)
            if connected_here:
                self.robot.disconnect()

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _drift(expected: SceneState, expected_T: npt.NDArray[np.float64] | None,
               state: PlanState, T_now: npt.NDArray[np.float64]) -> str:
        """Why the next verified plan no longer fits the world (see verify.plans), or ""."""
        held = state.held.obj.id if state.held else None
        now = SceneState(state.scene.objects, held)
        why = scene_moved(expected, now, ignore=(held,) if held else ())
        if not why and expected_T is not None:
            why = tool_moved(expected_T, T_now)
        return why

    def _resync_held(self, scene: SceneState) -> None:
        """After a step that did not finish, believe the gripper, not the plan: a stop
        during a place may have released the object, one during a pick may hold it."""
        try:
            held_now = self.robot.state().holding
        except RobotError:
            return
        if held_now is None:
            self.held = None
        elif self.held is None or self.held.obj.id != held_now:
            o = scene.get(held_now)
            self.held = Held(o, grasp_tcp_height(o) - o.bottom_z, o.position) if o else None

    def _initial_state(self, scene: SceneState) -> PlanState:
        held = self.held
        if scene.holding is not None and (held is None or held.obj.id != scene.holding):
            o = scene.get(scene.holding)
            if o is not None:
                held = Held(o, grasp_tcp_height(o) - o.bottom_z, o.position)
        if scene.holding is None:
            held = None
        return PlanState(scene, held)

    def _run_primitive(self, prim: Primitive) -> None:
        robot = self.robot
        if self.first_motion_t is None and isinstance(prim, Move | Grip):
            self.first_motion_t = time.perf_counter()
        robot.allowed_contacts = prim.allowed if isinstance(prim, Move | Grip) else frozenset()
        if isinstance(prim, Move):
            if prim.kind == "joint":
                res = robot.inverse_kinematics(prim.poses[-1], keep_configuration=True)
                if res.q is None:
                    p = prim.poses[-1][:3, 3]
                    raise RobotFault(f"no arm configuration reaches ({p[0]:.2f}, {p[1]:.2f}, "
                                       f"{p[2]:.2f}) m: {res.reason}")
                speed = self.joint_speed_rad_s * min(1.0, prim.speed / 0.15)
                speed = min(speed, joint_speed_for_tool_speed(robot.state().joints_rad, res.q,
                                                              prim.speed))
                robot.move_joints(res.q.tolist(), speed=speed)
            else:
                robot.move_path(list(prim.poses), speed=prim.speed)
        elif isinstance(prim, Grip):
            robot.set_gripper(prim.width_m)
            if prim.grasp is not None:
                robot.wait(0.15)
        else:
            robot.wait(prim.seconds)

    def _check_step(self, plan: SkillPlan) -> tuple[bool, str]:
        held_now = self.robot.state().holding
        expect = plan.expect.get("holding")
        if isinstance(expect, str):
            if held_now != expect:
                return False, f"{expect} is not in the gripper after the grasp"
            return True, f"holding {expect}"
        if plan.after.held is not None and held_now != plan.after.held.obj.id:
            return False, f"{plan.after.held.obj.id} slipped out of the gripper"
        if plan.after.held is None and plan.call.skill in ("place", "put_down", "throw",
                                                            "hand_over") and held_now:
            return False, f"{held_now} is still in the gripper"
        return True, "done"

    def _stopped(self, outcomes: list[StepOutcome], i: int, skill: str, message: str,
                 t0: float | None = None) -> ExecutionResult:
        duration = time.perf_counter() - t0 if t0 is not None else 0.0
        outcomes.append(StepOutcome(i, skill, False, message, duration))
        return ExecutionResult(ExecutionStatus.STOPPED, tuple(outcomes),
                               f"stopped at step {i + 1} ({skill}): {message}")

    def _safe_halt(self) -> None:
        try:
            self.robot.stop()
            self.robot.clear_stop()  # the halt already happened inside the fault
        except RobotError:
            pass

