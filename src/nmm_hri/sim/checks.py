"""Verifier checks that need the simulator: reachability and clearance.

Each is a callable (ActionProgram, SceneState) -> list[CheckResult] for
``Verifier(extra_checks=...)``:

- reachability: the skills are planned on the symbolic scene exactly as the executor will
  plan them, and every pose of every step must have an IK solution within the joint
  limits, away from the wrist singularity, with no joint jump along straight moves.
- clearance: a dry run of the same plan in a scratch copy of the simulation (kinematic
  sweep: the arm follows the planned joint path, a held object moves with the gripper):
  no contact between the arm, or what it carries, and any object other than the step's
  target.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
import numpy.typing as npt

from nmm_hri.execute.skills import (
    Grip,
    Move,
    SkillPlan,
    SkillPlanningError,
    plan_program,
)
from nmm_hri.messages import ActionProgram, CheckResult, SceneState
from nmm_hri.robot.kinematics import Q_HOME, fk_tool, ik_tool
from nmm_hri.robot.sim_robot import cartesian_waypoints, solve_waypoints
from nmm_hri.sim.world import SimWorld

Check = Callable[[ActionProgram, SceneState], list[CheckResult]]
JointsSource = Callable[[], Sequence[float]]

PENETRATION_M = 0.002  # deeper than this counts as a collision in the sweep
SWEEP_STEP_RAD = 0.04


def _where(i: int, plan: SkillPlan) -> str:
    return f"step {i + 1} ({plan.call.skill})"


def _joint_paths(plans: Sequence[SkillPlan], q_start: Sequence[float]
                 ) -> tuple[list[list[tuple[object, npt.NDArray[np.float64]]]], CheckResult | None]:
    """Per plan: (primitive, (N, 6) joint samples) for every move; or the first failure."""
    q = np.asarray(q_start, dtype=float)
    out: list[list[tuple[object, npt.NDArray[np.float64]]]] = []
    for i, plan in enumerate(plans):
        per: list[tuple[object, npt.NDArray[np.float64]]] = []
        for prim in plan.primitives:
            if not isinstance(prim, Move):
                per.append((prim, q[None, :].copy()))
                continue
            if prim.kind == "joint":
                res = ik_tool(prim.poses[-1], q)
                if res.q is None:
                    p = prim.poses[-1][:3, 3]
                    return out, CheckResult("reachability", False,
                                            f"{_where(i, plan)}: the arm cannot reach "
                                            f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m for "
                                            f"'{prim.label}': {res.reason}", i)
                n = max(2, math.ceil(float(np.max(np.abs(res.q - q))) / SWEEP_STEP_RAD) + 1)
                s = np.linspace(0.0, 1.0, n)[:, None]
                per.append((prim, q + s * (res.q - q)))
                q = res.q
            else:
                wps = cartesian_waypoints(fk_tool(q), prim.poses)
                qs, reason = solve_waypoints(wps, q)
                if qs is None:
                    return out, CheckResult("reachability", False,
                                            f"{_where(i, plan)}: '{prim.label}' is not "
                                            f"possible: {reason}", i)
                per.append((prim, qs[::2] if len(qs) > 2 else qs))
                q = qs[-1]
        out.append(per)
    return out, None


def make_reachability_check(joints: JointsSource | None = None) -> Check:
    """IK within limits for every pose of every step, from the arm's current joints
    (joints() gives them; home by default)."""

    def check_reachability(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        q0 = np.asarray(joints() if joints else Q_HOME, dtype=float)
        try:
            plans = plan_program(program.steps, scene, fk_tool(q0))
        except SkillPlanningError as exc:
            return [CheckResult("reachability", False, f"the robot cannot do this: {exc}")]
        _, failure = _joint_paths(plans, q0)
        if failure is not None:
            return [failure]
        return [CheckResult("reachability", True)]

    return check_reachability


def make_clearance_check(world: SimWorld) -> Check:
    """Dry run in a scratch copy of `world`'s simulation: the arm and what it carries must
    touch nothing but each step's targets."""
    model = world.model
    scratch = mujoco.MjData(model)
    robot_bodies = world.robot_bodies
    body_object = world.body_object
    table = world.table_geom
    obj_qadr = {oid: int(model.jnt_qposadr[model.body_jntadr[b]])
                for oid, b in world.object_body.items()}

    def pose_of(oid: str) -> npt.NDArray[np.float64]:
        b = world.object_body[oid]
        T = np.eye(4)
        T[:3, :3] = scratch.xmat[b].reshape(3, 3)
        T[:3, 3] = scratch.xpos[b]
        return T

    def set_pose(oid: str, T: npt.NDArray[np.float64]) -> None:
        a = obj_qadr[oid]
        scratch.qpos[a:a + 3] = T[:3, 3]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(9))
        scratch.qpos[a + 3:a + 7] = quat

    def check_clearance(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        q0 = np.array(world.data.qpos[:6])
        try:
            plans = plan_program(program.steps, scene, fk_tool(q0))
        except SkillPlanningError as exc:
            return [CheckResult("clearance", False, f"the robot cannot do this: {exc}")]
        paths, failure = _joint_paths(plans, q0)
        if failure is not None:
            return []  # reachability reports it
        scratch.qpos[:] = world.data.qpos
        scratch.qvel[:] = 0.0
        mujoco.mj_kinematics(model, scratch)
        held: str | None = scene.holding
        T_tcp_obj: npt.NDArray[np.float64] | None = None
        if held is not None and held in obj_qadr:
            T_tcp_obj = np.linalg.inv(fk_tool(q0)) @ pose_of(held)
        fingers = float(world.data.qpos[6])
        results: list[CheckResult] = []
        for i, (plan, per) in enumerate(zip(plans, paths, strict=True)):
            hits: dict[str, str] = {}
            for prim, qs in per:
                if isinstance(prim, Grip):
                    fingers = prim.width_m / 2.0 if prim.grasp is None else fingers
                    if prim.grasp is not None and prim.grasp in obj_qadr:
                        held = prim.grasp
                        T_tcp_obj = np.linalg.inv(fk_tool(qs[-1])) @ pose_of(held)
                    elif prim.grasp is None and held is not None:
                        after = plan.after.scene.get(held)
                        if after is not None and held in obj_qadr:
                            T = pose_of(held)
                            T[:3, 3] = (after.position[0], after.position[1],
                                        after.bottom_z + 0.001)
                            set_pose(held, T)
                        held, T_tcp_obj = None, None
                    continue
                if not isinstance(prim, Move):
                    continue
                allowed = set(prim.allowed) | set(plan.targets)
                for q in qs:
                    scratch.qpos[:6] = q
                    scratch.qpos[6] = scratch.qpos[7] = fingers
                    if held is not None and T_tcp_obj is not None:
                        set_pose(held, fk_tool(q) @ T_tcp_obj)
                    mujoco.mj_kinematics(model, scratch)
                    mujoco.mj_collision(model, scratch)
                    for k in range(scratch.ncon):
                        c = scratch.contact[k]
                        if c.dist > -PENETRATION_M:
                            continue
                        g1, g2 = int(c.geom1), int(c.geom2)
                        b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
                        for mover, other, og in ((b1, b2, g2), (b2, b1, g1)):
                            held_body = world.object_body.get(held) if held else None
                            is_arm = mover in robot_bodies
                            is_held = held_body is not None and mover == held_body
                            if not (is_arm or is_held):
                                continue
                            if other in robot_bodies or (held_body is not None
                                                         and other == held_body):
                                continue
                            if og == table:
                                if is_arm and not prim.allowed:
                                    hits.setdefault("the table", prim.label)
                                continue
                            oid = body_object.get(other)
                            if oid is None or oid in allowed:
                                continue
                            who = "the gripper" if is_arm else f"the {held}"
                            hits.setdefault(oid, f"{who} would hit {oid} during "
                                                 f"'{prim.label}'")
            for oid, why in hits.items():
                reason = why if oid != "the table" else (f"the arm would touch the table "
                                                         f"during '{why}'")
                results.append(CheckResult("clearance", False, f"{_where(i, plan)}: {reason}",
                                           i))
        return results or [CheckResult("clearance", True)]

    return check_clearance


def sim_checks(world: SimWorld) -> list[Check]:
    """Both simulator checks for Verifier(extra_checks=sim_checks(world))."""
    return [make_reachability_check(lambda: world.data.qpos[:6].tolist()),
            make_clearance_check(world)]
