"""Verifier checks that need the simulator: reachability and clearance.

Each is a callable (ActionProgram, SceneState) -> list[CheckResult] for
``Verifier(extra_checks=...)``:

- reachability: the skills are planned on the symbolic scene exactly as the executor will
  plan them, and every pose of every step must have an IK solution within the joint
  limits, away from the wrist singularity, with no joint jump along straight moves.
- clearance: a dry run of the same plan on a kinematic copy of the simulation (no physics:
  the arm follows the planned joint path, a held object moves with the gripper, and only
  collision detection runs, mj_collision on a copy of the model whose contact bits keep
  object-object and water pairs out): the arm links (shoulder to wrist 2) keep
  ARM_CLEARANCE_M from every object, targets included; the gripper and what it carries
  touch nothing but each step's targets.

Both checks share one plan and one joint path per (program, scene, joints): planning and IK
run once per verification; with a shared verify.plans.PlanCache the person checks and the
executor use the same plan.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from nmm_hri.messages import ActionProgram, CheckResult, SceneState
from nmm_hri.motion.plans import PlanCache, ProgramPlan
from nmm_hri.motion.skills import Grip, Move, SkillPlan
from nmm_hri.robot.kinematics import (
    Q_HOME,
    cartesian_waypoints,
    fk_tool,
    ik_tool,
    solve_waypoints,
)
from nmm_hri.sim.world import SimWorld

Check = Callable[[ActionProgram, SceneState], list[CheckResult]]
JointsSource = Callable[[], Sequence[float]]

PENETRATION_M = 0.002  # gripper or held object: deeper than this counts as a collision
ARM_CLEARANCE_M = 0.01  # arm links: nearer than this to any object counts as a collision
SWEEP_STEP_RAD = 0.04
# bodies of the arm proper: they may never touch an object (only the gripper may, and only
# the step's targets); base and shoulder sit on the table, so the table is ignored for them
ARM_LINKS = ("base", "shoulder", "upper_arm", "forearm", "wrist1", "wrist2")
FIXED_LINKS = ("base", "shoulder")


def _where(i: int, plan: SkillPlan) -> str:
    return f"step {i + 1} ({plan.call.skill})"


def _joint_paths(plans: Sequence[SkillPlan], q_start: ArrayLike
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
                res = ik_tool(prim.poses[-1], q, keep_configuration=True)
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


JointPaths = list[list[tuple[object, npt.NDArray[np.float64]]]]


class _JointPathCache:
    """The plan (from a shared PlanCache) and joint paths of the last (program, scene,
    joints): the reachability and clearance checks of one verification share them."""

    def __init__(self, plans: PlanCache | None = None) -> None:
        self.plans = plans or PlanCache()
        self._key: ProgramPlan | None = None
        self._value: tuple[list[SkillPlan] | None, JointPaths, CheckResult | None, str] | None \
            = None

    def get(self, program: ActionProgram, scene: SceneState, q0: npt.NDArray[np.float64]
            ) -> tuple[list[SkillPlan] | None, JointPaths, CheckResult | None, str]:
        entry = self.plans.get(program, scene, q0)
        if self._key is entry and self._value is not None:
            return self._value
        value: tuple[list[SkillPlan] | None, JointPaths, CheckResult | None, str]
        if entry.plans is None:
            value = (None, [], None, entry.error)
        else:
            plans = list(entry.plans)
            paths, failure = _joint_paths(plans, q0)
            value = (plans, paths, failure, "")
        self._key, self._value = entry, value
        return value


def make_reachability_check(joints: JointsSource | None = None,
                            cache: _JointPathCache | None = None) -> Check:
    """IK within limits for every pose of every step, from the arm's current joints
    (joints() gives them; home by default)."""
    cache = cache or _JointPathCache()

    def check_reachability(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        q0 = np.asarray(joints() if joints else Q_HOME, dtype=float)
        plans, _, failure, error = cache.get(program, scene, q0)
        if plans is None:
            return [CheckResult("reachability", False, f"the robot cannot do this: {error}")]
        if failure is not None:
            return [failure]
        return [CheckResult("reachability", True)]

    return check_reachability


def kinematic_model(world: SimWorld) -> mujoco.MjModel:
    """A copy of the world's model for collision queries only: objects and the table collide
    with the robot (and with a held object, see `_hold`) but not with each other; water
    never; the arm links get ARM_CLEARANCE_M of margin."""
    m = copy.deepcopy(world.model)
    robot = world.robot_bodies
    arm = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ARM_LINKS}
    fixed = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in FIXED_LINKS}
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if b in world.water_bodies:
            m.geom_contype[g] = m.geom_conaffinity[g] = 0
        elif b in robot:
            if b in arm and b not in fixed:
                m.geom_margin[g] = ARM_CLEARANCE_M
        elif m.geom_contype[g] or m.geom_conaffinity[g]:
            m.geom_contype[g], m.geom_conaffinity[g] = 1, 2
    return m


def make_clearance_check(world: SimWorld, cache: _JointPathCache | None = None) -> Check:
    """Dry run on a kinematic copy of `world`: the arm links keep clear of every object, the
    gripper and what it carries touch nothing but each step's targets."""
    cache = cache or _JointPathCache()
    model = kinematic_model(world)
    scratch = mujoco.MjData(model)
    body_object = world.body_object
    table = world.table_geom
    arm_bodies = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ARM_LINKS}
    fixed_bodies = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in FIXED_LINKS}
    robot_bodies = world.robot_bodies
    geom_body = model.geom_bodyid
    obj_qadr = {oid: int(model.jnt_qposadr[model.body_jntadr[b]])
                for oid, b in world.object_body.items()}
    obj_geoms = {oid: range(int(model.body_geomadr[b]), int(model.body_geomadr[b])
                            + int(model.body_geomnum[b]))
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

    def hold(oid: str | None, on: bool) -> None:
        """A held object collides with everything (its hits are the carried-object check)."""
        if oid is None or oid not in obj_geoms:
            return
        for g in obj_geoms[oid]:
            model.geom_contype[g], model.geom_conaffinity[g] = (3, 3) if on else (1, 2)

    def check_clearance(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        q0 = np.array(world.data.qpos[:6])
        plans, paths, failure, error = cache.get(program, scene, q0)
        if plans is None:
            return [CheckResult("clearance", False, f"the robot cannot do this: {error}")]
        if failure is not None:
            return []  # reachability reports it
        scratch.qpos[:] = world.data.qpos
        scratch.qvel[:] = 0.0
        mujoco.mj_kinematics(model, scratch)
        held: str | None = scene.holding
        T_tcp_obj: npt.NDArray[np.float64] | None = None
        if held is not None and held in obj_qadr:
            T_tcp_obj = np.linalg.inv(fk_tool(q0)) @ pose_of(held)
            hold(held, True)
        fingers = float(world.data.qpos[6])
        results: list[CheckResult] = []
        try:
            for i, (plan, per) in enumerate(zip(plans, paths, strict=True)):
                hits: dict[str, str] = {}
                for prim, qs in per:
                    if isinstance(prim, Grip):
                        fingers = prim.width_m / 2.0 if prim.grasp is None else fingers
                        if prim.grasp is not None and prim.grasp in obj_qadr:
                            held = prim.grasp
                            hold(held, True)
                            T_tcp_obj = np.linalg.inv(fk_tool(qs[-1])) @ pose_of(held)
                        elif prim.grasp is None and held is not None:
                            after = plan.after.scene.get(held)
                            if after is not None and held in obj_qadr:
                                T = pose_of(held)
                                T[:3, 3] = (after.position[0], after.position[1],
                                            after.bottom_z + 0.001)
                                set_pose(held, T)
                            hold(held, False)
                            held, T_tcp_obj = None, None
                        continue
                    if not isinstance(prim, Move):
                        continue
                    allowed = set(prim.allowed) | set(plan.targets)
                    held_body = world.object_body.get(held) if held else None
                    for q in qs:
                        scratch.qpos[:6] = q
                        scratch.qpos[6] = scratch.qpos[7] = fingers
                        if held is not None and T_tcp_obj is not None:
                            set_pose(held, fk_tool(q) @ T_tcp_obj)
                        mujoco.mj_kinematics(model, scratch)
                        mujoco.mj_collision(model, scratch)
                        for k in range(scratch.ncon):
                            c = scratch.contact[k]
                            g1, g2 = int(c.geom1), int(c.geom2)
                            b1, b2 = int(geom_body[g1]), int(geom_body[g2])
                            for mover, other, og in ((b1, b2, g2), (b2, b1, g1)):
                                is_robot = mover in robot_bodies
                                is_held = held_body is not None and mover == held_body
                                if not (is_robot or is_held):
                                    continue
                                if is_held and other in arm_bodies and c.dist < 0.0:
                                    # the carried object swung into the arm's own links
                                    # (a tilted bottle against the upper arm pivots in
                                    # the grasp and does not pour)
                                    hits.setdefault(f"{held}@arm", f"the {held} would hit "
                                                    f"the arm during '{prim.label}'")
                                    continue
                                if other in robot_bodies or (held_body is not None
                                                             and other == held_body):
                                    continue
                                is_link = mover in arm_bodies
                                if is_link:
                                    if og == table and mover in fixed_bodies:
                                        continue
                                    if c.dist >= ARM_CLEARANCE_M:
                                        continue
                                elif c.dist > -PENETRATION_M:
                                    continue
                                if og == table:
                                    if is_link or (is_robot and not prim.allowed):
                                        hits.setdefault("the table", prim.label)
                                    continue
                                oid = body_object.get(other)
                                if oid is None:
                                    continue
                                if is_link:
                                    hits.setdefault(oid, f"the arm would pass within "
                                                    f"{ARM_CLEARANCE_M * 100:.0f} cm of {oid} "
                                                    f"during '{prim.label}'")
                                    continue
                                if oid in allowed:
                                    continue
                                who = "the gripper" if is_robot else f"the {held}"
                                hits.setdefault(oid, f"{who} would hit {oid} during "
                                                     f"'{prim.label}'")
                for oid, why in hits.items():
                    reason = why if oid != "the table" else (f"the arm would touch the table "
                                                             f"during '{why}'")
                    results.append(CheckResult("clearance", False,
                                               f"{_where(i, plan)}: {reason}", i))
        finally:
            hold(held, False)
        return results or [CheckResult("clearance", True)]

    return check_clearance


def sim_checks(world: SimWorld, plans: PlanCache | None = None) -> list[Check]:
    """Both simulator checks for Verifier(extra_checks=sim_checks(world)); they share one
    plan and joint path per verification. plans: a PlanCache shared with other checks and
    the verifier (Verifier(plans=...)), so the program is planned once for all of them."""
    cache = _JointPathCache(plans)
    return [make_reachability_check(lambda: world.data.qpos[:6].tolist(), cache),
            make_clearance_check(world, cache)]
