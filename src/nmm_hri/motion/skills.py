"""The robot skills as motion plans, parameterised by the objects' position, height and width.

Each skill call becomes a list of primitives (joint moves, straight tool moves, gripper
actions, pauses) computed from the SceneState alone, as the paper does: the width b sets
the gripper opening, the height h sets a collision-free approach, and every transit lifts
above the tallest object on the table (plus what the gripper carries). The same plan is
executed on the robot, checked for reachability by IK, and swept for clearance.

Directions are the user's (who sits across the table at +x facing the robot): "left" is
-y, "right" is +y, "away" (from the user) is -x, "toward_user" is +x.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from nmm_hri.api import GRIPPER_MAX_OPENING_M, MAX_TOOL_SPEED_M_S
from nmm_hri.errors import NmmHriError
from nmm_hri.messages import Floats, SceneObject, SceneState, SkillCall, Vec3
from nmm_hri.robot.geometry import UR3E_LINK_CAPSULES
from nmm_hri.robot.kinematics import (
    _DH_CONST,
    DH_A,
    DH_ALPHA,
    DH_D,
    MAX_JOINT_JUMP_RAD,
    Q_HOME,
    fk_tool,
    ik_tool,
    iter_cartesian_waypoints,
    pose,
    rot_y,
    top_down_pose,
    top_down_rotation,
)

Mat4 = npt.NDArray[np.float64]

# gripper geometry (see sim/scene.py): fingertips 11 mm below the TCP, palm 45 mm above it
TIP_BELOW_TCP = 0.011
PALM_ABOVE_TCP = 0.045
APPROACH_ABOVE_M = 0.05  # fingertips this far above an object's top before descending
TRANSIT_CLEARANCE_M = 0.05  # over the tallest object during a transit
VIA_RADIUS_M = 0.24  # where a transit too low over the table passes high by the base
OPENING_MARGIN_M = 0.025
DEFAULT_SPEED_M_S = 0.15
APPROACH_SPEED_M_S = 0.08
RIM_BELOW_PALM_M = 0.02  # a vessel is grasped with its rim this far below the palm
DIRECTION_VECTORS: dict[str, tuple[float, float]] = {
    "left": (0.0, -1.0), "right": (0.0, 1.0), "away": (-1.0, 0.0), "toward_user": (1.0, 0.0),
}
WIPE_AMPLITUDE_M = 0.04
# tool yaw relative to the target's radial direction, in the order tried (the first with
# room wins); the whole circle so a crowded side can be avoided
POUR_BETAS_DEG = (135.0, 120.0, 150.0, 105.0, -135.0, -120.0, 165.0, 90.0, -150.0, -105.0,
                  180.0, -165.0, 75.0, -90.0, 60.0, -75.0, 45.0, -60.0, 30.0, -45.0)
# extra height of the whole pour where the wrist would meet a tall neighbour (the bin) at
# the usual height; the water still falls into the target from 4.5 + lift cm over its rim
POUR_LIFTS_M = (0.0, 0.03, 0.06, 0.09)
# where no direction and lift works (a far target: the upright start is out of reach), the
# lip starts this far along the pour direction and slides back while tilting; 4 cm keeps it
# within a cup's opening at the first tilt steps, long before the water leaves
POUR_APPROACHES_M = (0.04, 0.08)
POUR_APPROACH_DONE_RAD = math.radians(30.0)
POUR_CARRY_TILT_RAD = math.radians(20.0)  # most the vessel may lean on its way to the pour
HELD_CLEARANCE_M = 0.02  # the held vessel from the arm's own links along a pour
POUR_SINGULARITY_SIN = 0.2  # keep |sin q5| above this along the tilt (IK refuses < 0.12)


class SkillPlanningError(NmmHriError):
    """A skill cannot be planned in this scene; the message says why in plain words."""


# ----------------------------------------------------------------------------- primitives


@dataclass(frozen=True)
class Move:
    """kind "joint": joint-space move to the IK of poses[-1] (in the arm's current
    configuration where it reaches); "line": straight tool moves through poses.
    allowed: object ids the arm may touch during it."""

    kind: str
    poses: tuple[Mat4, ...]
    speed: float
    allowed: frozenset[str] = frozenset()
    label: str = ""


@dataclass(frozen=True)
class Grip:
    """Move the fingers to width_m. grasp: the object expected between them afterwards
    (None when releasing)."""

    width_m: float
    grasp: str | None = None
    allowed: frozenset[str] = frozenset()
    label: str = ""


@dataclass(frozen=True)
class Pause:
    seconds: float
    label: str = ""


Primitive = Move | Grip | Pause


@dataclass(frozen=True)
class Held:
    """What the gripper carries: the object as it was, and how it is held."""

    obj: SceneObject
    tcp_above_bottom_m: float  # TCP height above the object's bottom
    picked_from: Vec3  # its bounding-box centre when picked


@dataclass(frozen=True)
class PlanState:
    """The symbolic world a plan is made in: objects and what is held."""

    scene: SceneState
    held: Held | None = None

    def obstacles(self, exclude: Sequence[str] = ()) -> list[SceneObject]:
        held_id = self.held.obj.id if self.held else None
        return [o for o in self.scene.objects if o.id != held_id and o.id not in exclude]


@dataclass(frozen=True)
class SkillPlan:
    call: SkillCall
    primitives: tuple[Primitive, ...]
    after: PlanState
    targets: frozenset[str] = field(default_factory=frozenset)
    expect: dict[str, object] = field(default_factory=dict)  # what the outcome should be


# ----------------------------------------------------------------------------- helpers


def _speed(call: SkillCall) -> float:
    v = call.arg("speed")
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(min(max(float(v), 0.01), MAX_TOOL_SPEED_M_S))
    return DEFAULT_SPEED_M_S


def _obj(state: PlanState, call: SkillCall, name: str) -> SceneObject:
    value = call.arg(name)
    if not isinstance(value, str):
        raise SkillPlanningError(f"{call.skill} needs {name}")
    o = state.scene.get(value)
    if o is None:
        raise SkillPlanningError(f"{value} is not on the table")
    return o


def radial_yaw(x: float, y: float) -> float:
    """The yaw (rad) of the ray from the base through (x, y): grasps approach along it, and
    boxes (towel, rubbish) lie with their long side on it, so the fingers, which close
    tangentially, close across their short side."""
    return math.atan2(y, x)


def max_reach_z(x: float, y: float) -> float:
    """Highest top-down TCP height the arm reaches at (x, y) (measured by IK, 1 cm steps)."""
    r = math.hypot(x, y)
    # from IK over the workspace (sim/README.md): 0.39 m up to r=0.2, falling to 0.19 at 0.48
    if r <= 0.2:
        return 0.38
    return max(0.1, 0.38 - (r - 0.2) * 0.68)


def clear_z(state: PlanState, exclude: Sequence[str] = ()) -> float:
    """TCP height that carries the gripper and what it holds over the tallest object."""
    tops = [o.top_z for o in state.obstacles(exclude)]
    hang = TIP_BELOW_TCP
    if state.held is not None:
        hang = max(hang, state.held.tcp_above_bottom_m)
    return max(max([0.0, *tops]) + TRANSIT_CLEARANCE_M + hang, 0.12)


def transit_z(state: PlanState, xy_points: Sequence[tuple[float, float]],
              exclude: Sequence[str] = ()) -> float:
    """TCP height for a transit: over the tallest object, counting the carried object, as
    far as the arm reaches up at xy_points."""
    cap = min(max_reach_z(x, y) for x, y in xy_points) - 0.01
    return float(min(clear_z(state, exclude), cap))


def grasp_tcp_height(o: SceneObject) -> float:
    """Where the TCP goes to grasp o: vessels and tall things near the top (rim 2 cm below
    the palm), low things at mid height, fingertips never below 4 mm over the table."""
    tall = o.height_m > 0.06
    z = o.top_z + RIM_BELOW_PALM_M - PALM_ABOVE_TCP if tall else o.position[2]
    return max(z, o.bottom_z + TIP_BELOW_TCP + 0.004)


def _up_to(T: Mat4, z: float) -> Mat4:
    out = T.copy()
    out[2, 3] = z
    return out


def _at(xy: Floats, z: float, yaw: float) -> Mat4:
    return top_down_pose((float(xy[0]), float(xy[1]), z), yaw)


def _moved(o: SceneObject, xy: Sequence[float], bottom_z: float) -> SceneObject:
    return replace(o, position=(float(xy[0]), float(xy[1]), bottom_z + o.height_m / 2.0))


def _with_object(scene: SceneState, o: SceneObject, holding: str | None) -> SceneState:
    objs = tuple(o if x.id == o.id else x for x in scene.objects)
    return SceneState(objects=objs, holding=holding)


def _free_spot(state: PlanState, preferred: Sequence[tuple[float, float]], radius: float,
               exclude: Sequence[str] = ()) -> tuple[float, float]:
    """The first preferred spot with room for a footprint of `radius`, else the roomiest."""
    obstacles = state.obstacles(exclude)
    best, best_gap = preferred[0], -math.inf
    for x, y in preferred:
        gap = min([math.hypot(x - o.position[0], y - o.position[1]) - 0.6 * o.width_m
                   for o in obstacles] + [1.0]) - radius
        if gap >= 0.04:
            return (x, y)
        if gap > best_gap:
            best, best_gap = (x, y), gap
    return best


def _transit(state: PlanState, T_from: Mat4 | None, goal_xy: Sequence[float], goal_yaw: float,
             speed: float, exclude: Sequence[str] = (), arrive_z: float | None = None
             ) -> tuple[list[Primitive], float]:
    """Lift straight up, joint move to above the goal (no lower than arrive_z). Returns
    primitives and the height."""
    pts = [(float(goal_xy[0]), float(goal_xy[1]))]
    if T_from is not None:
        pts.append((float(T_from[0, 3]), float(T_from[1, 3])))
    z = transit_z(state, pts, exclude)
    prims: list[Primitive] = []
    allowed = frozenset([state.held.obj.id]) if state.held else frozenset()
    if T_from is not None and T_from[2, 3] < z - 0.005:
        prims.append(Move("line", (_up_to(T_from, z),), speed, allowed, "lift"))
    needed = clear_z(state, exclude)
    if T_from is not None and needed > z + 0.005:
        # stretched out, the arm cannot lift what it carries over the tallest object (a
        # bottle over the bin): pass high by the base on the way, where it reaches higher
        a0 = math.atan2(T_from[1, 3], T_from[0, 3])
        a1 = math.atan2(float(goal_xy[1]), float(goal_xy[0]))
        mid = a0 + math.remainder(a1 - a0, 2 * math.pi) / 2.0
        via = (VIA_RADIUS_M * math.cos(mid), VIA_RADIUS_M * math.sin(mid))
        z_via = min(needed, max_reach_z(*via) - 0.01)
        yaw0 = math.atan2(T_from[1, 0], T_from[0, 0])
        yaw = yaw0 + math.remainder(goal_yaw - yaw0, 2 * math.pi) / 2.0
        prims.append(Move("joint", (_at(via, z_via, yaw),), speed, allowed, "transit high"))
    z_goal = z if arrive_z is None else max(z, arrive_z)
    prims.append(Move("joint", (_at(goal_xy, z_goal, goal_yaw),), speed, allowed, "transit"))
    return prims, z


# ----------------------------------------------------------------------------- skills


def plan_home(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    speed = _speed(call)
    T_home = fk_tool(Q_HOME)
    prims: list[Primitive] = []
    if T_now is not None:
        z = transit_z(state, [(T_now[0, 3], T_now[1, 3])])
        if T_now[2, 3] < z - 0.005:
            allowed = frozenset([state.held.obj.id]) if state.held else frozenset()
            prims.append(Move("line", (_up_to(T_now, z),), speed, allowed, "lift"))
    prims.append(Move("joint", (T_home,), speed, label="home"))
    return SkillPlan(call, tuple(prims), state)


def plan_pick(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    o = _obj(state, call, "object")
    if state.held is not None:
        raise SkillPlanningError(f"the gripper already holds {state.held.obj.id}")
    if o.width_m > GRIPPER_MAX_OPENING_M:
        raise SkillPlanningError(f"{o.id} is {o.width_m * 100:.0f} cm wide, wider than the "
                                 "gripper opens")
    speed = _speed(call)
    x, y = o.position[0], o.position[1]
    yaw = radial_yaw(x, y)
    z_grasp = grasp_tcp_height(o)
    z_pre = o.top_z + APPROACH_ABOVE_M + TIP_BELOW_TCP
    opening = min(GRIPPER_MAX_OPENING_M, o.width_m + OPENING_MARGIN_M)
    prims, z_t = _transit(state, T_now, (x, y), yaw, speed)
    target = frozenset([o.id])
    prims += [
        Grip(opening, None, frozenset(), "open"),
        Move("line", (_at((x, y), max(z_pre, z_grasp), yaw),), speed, frozenset(), "approach"),
        Move("line", (_at((x, y), z_grasp, yaw),), min(speed, APPROACH_SPEED_M_S), target,
             "descend"),
        Grip(0.0, o.id, target, "grasp"),
    ]
    held = Held(o, z_grasp - o.bottom_z, o.position)
    after = PlanState(state.scene if state.scene.holding == o.id else
                      SceneState(state.scene.objects, o.id), held)
    z_lift = transit_z(after, [(x, y)])
    prims.append(Move("line", (_at((x, y), z_lift, yaw),), min(speed, 0.12), target, "lift"))
    del z_t
    return SkillPlan(call, tuple(prims), after, target, {"holding": o.id})


def _release_at(state: PlanState, T_now: Mat4 | None, xy: Sequence[float], bottom_z: float,
                speed: float, call: SkillCall, targets: frozenset[str], label: str,
                drop_m: float = 0.004) -> SkillPlan:
    assert state.held is not None
    held = state.held
    yaw = radial_yaw(xy[0], xy[1])
    prims, z_t = _transit(state, T_now, xy, yaw, speed, exclude=tuple(targets))
    z_release = bottom_z + drop_m + held.tcp_above_bottom_m
    allowed = targets | {held.obj.id}
    opening = GRIPPER_MAX_OPENING_M  # wide open: a turned object must not stay pinched
    prims += [
        Move("line", (_at(xy, z_release, yaw),), min(speed, APPROACH_SPEED_M_S), allowed,
             f"lower onto {label}"),
        Grip(opening, None, allowed, "release"),
    ]
    moved = _moved(held.obj, xy, bottom_z)
    after = PlanState(_with_object(state.scene, moved, None), None)
    z_up = transit_z(after, [(float(xy[0]), float(xy[1]))])
    prims.append(Move("line", (_at(xy, max(z_up, z_release + 0.02), yaw),), speed, allowed,
                      "retreat"))
    return SkillPlan(call, tuple(prims), after, targets | {held.obj.id},
                     {"object": held.obj.id, "at": (float(xy[0]), float(xy[1]), bottom_z)})


def _support_z(target: SceneObject) -> float:
    """Where a thing put on/into target rests: inside a container on its floor, on top of
    anything else."""
    if target.is_container and target.cls != "plate":
        return target.bottom_z + 0.006
    return target.top_z


def plan_place(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None:
        raise SkillPlanningError("place needs something in the gripper")
    target = _obj(state, call, "target")
    xy = (target.position[0], target.position[1])
    return _release_at(state, T_now, xy, _support_z(target), _speed(call), call,
                       frozenset([target.id]), target.id)


def plan_put_down(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None:
        raise SkillPlanningError("put_down needs something in the gripper")
    p = state.held.picked_from
    bottom = p[2] - state.held.obj.height_m / 2.0
    return _release_at(state, T_now, (p[0], p[1]), bottom, _speed(call), call, frozenset(),
                       "the table")


def plan_hand_over(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None:
        raise SkillPlanningError("hand_over needs something in the gripper")
    spots = []
    for r in (0.42, 0.39, 0.36):
        for deg in (0, 12, -12, 24, -24, 36, -36, 48, -48):
            a = math.radians(deg)
            spots.append((r * math.cos(a), r * math.sin(a)))
    xy = _free_spot(state, spots, state.held.obj.width_m / 2.0)
    bottom = 0.0
    plan = _release_at(state, T_now, xy, bottom, _speed(call), call, frozenset(),
                       "the table by the user")
    return plan


def plan_throw(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None:
        raise SkillPlanningError("throw needs something in the gripper")
    bin_ = _obj(state, call, "bin")
    held = state.held
    xy = (bin_.position[0], bin_.position[1])
    yaw = radial_yaw(*xy)
    speed = _speed(call)
    prims, z_t = _transit(state, T_now, xy, yaw, speed)
    z_drop = max(bin_.top_z + 0.03 + held.tcp_above_bottom_m, z_t - 0.05)
    allowed = frozenset([held.obj.id])
    prims += [
        Move("line", (_at(xy, min(z_drop, z_t), yaw),), speed, allowed, "over the bin"),
        Grip(GRIPPER_MAX_OPENING_M, None, allowed, "let go"),
        Pause(0.4, "fall"),
    ]
    moved = _moved(held.obj, xy, bin_.bottom_z + 0.006)
    after = PlanState(_with_object(state.scene, moved, None), None)
    return SkillPlan(call, tuple(prims), after, frozenset([bin_.id, held.obj.id]),
                     {"object": held.obj.id, "bin": bin_.id})


def pour_poses(held: Held, target: SceneObject, angle_rad: float, beta_rad: float,
               steps: int = 12, lift_m: float = 0.0, approach_m: float = 0.0,
               start_lift_m: float | None = None) -> list[Mat4]:
    """TCP poses tilting the held vessel from upright to angle_rad over the target.

    The tool yaw is the target's radial direction plus beta; the tilt is about the tool's
    y axis (the fingers' axis), so the rim on the tool's +x side goes down. That lip moves
    from above the target (vessel bottom 3 cm over the target's top) down to 4.5 cm over
    the target's rim while tilting, so the water leaves over the target's middle; lift_m
    raises the whole path (start_lift_m, if given, its upright start instead). approach_m
    starts the lip that far along the pour direction (towards the base when the tool faces
    it) and slides it back by POUR_APPROACH_DONE_RAD of tilt, before any water leaves: the
    upright start over a far target is out of reach where the tilted poses are not."""
    o = held.obj
    radius = o.width_m / 2.0
    rim_tool_z = held.tcp_above_bottom_m - o.height_m  # rim height in the tool frame (z down)
    lip_local = np.array([radius, 0.0, rim_tool_z])
    tx, ty = target.position[0], target.position[1]
    psi = radial_yaw(tx, ty)
    R0 = top_down_rotation(psi + beta_rad)
    x_dir = R0[:, 0]
    lip_xy = np.array([tx, ty]) - 0.012 * x_dir[:2]  # a little short of the centre
    z_start = target.top_z + 0.03 + o.height_m + (lift_m if start_lift_m is None
                                                  else start_lift_m)
    z_end = target.top_z + 0.045 + lift_m
    poses = []
    for k in range(steps + 1):
        s = k / steps
        a = s * angle_rad
        R = R0 @ rot_y(-a)
        frac = min(1.0, a / max(math.radians(90.0), 1e-6)) if angle_rad > 0 else 0.0
        shift = approach_m * max(0.0, 1.0 - a / POUR_APPROACH_DONE_RAD)
        lip = np.array([lip_xy[0] + shift * x_dir[0], lip_xy[1] + shift * x_dir[1],
                        (1 - frac) * z_start + frac * z_end])
        p = lip - R @ lip_local
        poses.append(pose(R, p))
    return poses


def _line_path(T_poses: Sequence[Mat4], q: Floats) -> npt.NDArray[np.float64] | None:
    """The joints along straight tool moves through T_poses from joints q, as the robot and
    the verifier solve them (robot.kinematics.solve_waypoints), kept clear of the wrist
    singularity with margin; None where that fails.

    The same waypoints (iter_cartesian_waypoints) and the same IK nearest the previous joints
    as solve_waypoints, made one at a time so that a path stops at its first failing
    waypoint (out of reach, a joint jump, or near the singularity) instead of solving the
    rest first: most candidate pours fail part way."""
    qa = np.asarray(q, dtype=float)
    qs = [qa]
    # stop early well inside the margin; the exact test (as before) runs on the whole path
    early_sin = POUR_SINGULARITY_SIN - 1e-6
    if abs(math.sin(float(qa[4]))) < early_sin:
        return None
    for W in iter_cartesian_waypoints(fk_tool(q), T_poses):
        res = ik_tool(W, qs[-1])
        if res.q is None:
            return None
        if float(np.max(np.abs(res.q - qs[-1]))) > MAX_JOINT_JUMP_RAD:
            return None
        if abs(math.sin(float(res.q[4]))) < early_sin:
            return None
        qs.append(res.q)
    out = np.array(qs, dtype=float)
    if float(np.min(np.abs(np.sin(out[:, 4])))) < POUR_SINGULARITY_SIN:
        return None
    return out


def _tool_down_batch(qs: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Tool z . world z (-1: pointing down) for every joint vector in qs (N, 6) at once,
    the product fk_flange takes (up to rounding)."""
    c, s = np.cos(qs), np.sin(qs)
    A = np.broadcast_to(_DH_CONST, (len(qs), 6, 4, 4)).copy()
    A[:, :, 0, :] = c[:, :, None] * _DH_CONST[None, :, 0, :] \
        - s[:, :, None] * _DH_CONST[None, :, 1, :]
    A[:, :, 1, :] = s[:, :, None] * _DH_CONST[None, :, 0, :] \
        + c[:, :, None] * _DH_CONST[None, :, 1, :]
    T = A[:, 0] @ A[:, 1] @ A[:, 2] @ A[:, 3] @ A[:, 4] @ A[:, 5]
    down: npt.NDArray[np.float64] = T[:, 2, 2]
    return down


def _joint_move_tilt(qa: npt.NDArray[np.float64], qb: npt.NDArray[np.float64], n: int
                     ) -> float:
    """The largest tilt of the tool from top-down at n samples of the joint move qa -> qb
    (radians). Taken for all samples at once; where that lands within a hair of
    POUR_CARRY_TILT_RAD (the only use of it), one sample at a time as fk_tool takes it, so
    the comparison is exactly as before."""
    samples = np.linspace(0.0, 1.0, n)
    down = _tool_down_batch(qa[None, :] + samples[:, None] * (qb - qa)[None, :])
    tilt = float(np.max(np.arccos(np.clip(-down, -1.0, 1.0))))
    if abs(tilt - POUR_CARRY_TILT_RAD) > 1e-7:
        return tilt
    tilt = 0.0
    for s in samples:
        d = fk_tool(qa + s * (qb - qa))[2, 2]  # tool z . world z (-1: down)
        tilt = max(tilt, math.acos(max(-1.0, min(1.0, -float(d)))))
    return tilt


def _joints_after(prims: Sequence[Primitive], q: Floats
                  ) -> tuple[npt.NDArray[np.float64] | None, float]:
    """The joints at the end of the moves in prims from joints q, solved as the robot
    solves them (IK nearest the current joints), or None where a move fails; and the
    largest tilt of the tool from top-down along the joint moves (radians): a joint move
    to another wrist branch swings the tool over and would spill what it carries."""
    qa = np.asarray(q, dtype=float)
    tilt = 0.0
    for prim in prims:
        if not isinstance(prim, Move):
            continue
        if prim.kind == "joint":
            res = ik_tool(prim.poses[-1], qa, keep_configuration=True)
            if res.q is None:
                return None, tilt
            n = max(2, math.ceil(float(np.max(np.abs(res.q - qa))) / 0.05) + 1)
            tilt = max(tilt, _joint_move_tilt(qa, res.q, n))
            qa = res.q
        else:
            path = _line_path(prim.poses, qa)
            if path is None:
                return None, tilt
            qa = path[-1]
    return qa, tilt


# the arm links the verifier keeps ARM_CLEARANCE_M from every object (upper arm to wrist 2
# of the arm's one outline, robot/geometry.py): per body index, (radius, start, end)
# segments in the body frame; the joint housings are taken as capsules along their axis
_LINK_SEGMENTS: dict[int, tuple[tuple[float, tuple[float, float, float],
                                      tuple[float, float, float]], ...]] = {
    k: tuple((r, a, b) for frame, a, b, r in UR3E_LINK_CAPSULES if frame == k)
    for k in (1, 2, 3, 4)}
_DH_LOCAL = [np.array([[1.0, 0.0, 0.0, DH_A[i]],
                       [0.0, math.cos(DH_ALPHA[i]), -math.sin(DH_ALPHA[i]), 0.0],
                       [0.0, math.sin(DH_ALPHA[i]), math.cos(DH_ALPHA[i]), DH_D[i]],
                       [0.0, 0.0, 0.0, 1.0]]) for i in range(6)]
ARM_CLEARANCE_M = 0.01  # as the verifier's clearance check (sim/checks.py)
ARM_CLEARANCE_MARGIN_M = 0.008  # on top: the verifier samples the path a little differently


def _segment_samples() -> dict[int, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """Per body: points along its segments (about 1 cm apart, body frame) and their radii."""
    out = {}
    for i, segments in _LINK_SEGMENTS.items():
        pts: list[npt.NDArray[np.float64]] = []
        radii: list[float] = []
        for r, a, b in segments:
            pa, pb = np.asarray(a), np.asarray(b)
            n = max(2, math.ceil(float(np.linalg.norm(pb - pa)) / 0.01) + 1)
            pts.extend((1 - t) * pa + t * pb for t in np.linspace(0.0, 1.0, n))
            radii.extend([r] * n)
        out[i] = (np.array(pts), np.array(radii))
    return out


_SEGMENT_SAMPLES = _segment_samples()


def _link_points_batch(qs: Sequence[Floats]
                       ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Points along the arm links' axes for every joint vector in qs (N, 6) at once:
    (N * M, 3) points and their (N * M,) link radii, M points per configuration."""
    q = np.array([np.asarray(v, dtype=float)[:6] for v in qs]).reshape(-1, 6)
    n = len(q)
    T = np.tile(np.eye(4), (n, 1, 1))
    pts, radii = [], []
    for i in range(5):
        Rz = np.tile(np.eye(4), (n, 1, 1))
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        Tb = T @ Rz
        if i in _SEGMENT_SAMPLES:
            local, r = _SEGMENT_SAMPLES[i]
            pts.append(np.einsum("nij,mj->nmi", Tb[:, :3, :3], local) + Tb[:, None, :3, 3])
            radii.append(np.broadcast_to(r, (n, len(r))))
        T = Tb @ _DH_LOCAL[i]
    return (np.concatenate(pts, axis=1).reshape(-1, 3),
            np.concatenate(radii, axis=1).reshape(-1))


def _link_points(q: Floats) -> list[tuple[npt.NDArray[np.float64], float]]:
    """Points along the arm links' axes (about 1 cm apart) with the link radius."""
    pts, radii = _link_points_batch([q])
    return [(p, float(r)) for p, r in zip(pts, radii, strict=True)]


def _object_radius(o: SceneObject) -> float:
    # the bin is a square box seen as its inscribed cylinder plus a little of the corners;
    # the verifier checks its true shape
    return o.width_m * (0.55 if o.cls == "bin" else 0.52)


def arm_clearance(qs: Sequence[Floats], objects: Sequence[SceneObject]) -> float:
    """Smallest distance between the arm links (upper arm to wrist 2) and any object (as an
    upright cylinder of its width and height) or the table top (z = 0) along the joint
    samples qs (metres)."""
    if len(qs) == 0:
        return math.inf
    pts, radii = _link_points_batch(qs)
    best = float(np.min(pts[:, 2] - radii))  # the table
    if objects:
        cxy = np.array([o.position[:2] for o in objects])
        rad = np.array([_object_radius(o) for o in objects])
        lo = np.array([o.bottom_z for o in objects])
        hi = np.array([o.top_z for o in objects])
        dr = np.maximum(0.0, np.linalg.norm(pts[:, None, :2] - cxy[None], axis=2) - rad)
        dz = np.maximum(0.0, np.maximum(lo - pts[:, 2:3], pts[:, 2:3] - hi))
        best = min(best, float(np.min(np.hypot(dr, dz) - radii[:, None])))
    return best


def held_clearance(qs: Sequence[Floats], held: Held) -> float:
    """Smallest distance between the arm links (upper arm to wrist 2) and the held object
    (a cylinder of its width along the tool axis) along the joint samples qs (metres): a
    vessel tilted near the base swings its bottom into the arm's own upper arm."""
    if len(qs) == 0:
        return math.inf
    pts, radii = _link_points_batch(qs)
    m = len(pts) // len(qs)
    o = held.obj
    best = math.inf
    for k, q in enumerate(qs):
        T = fk_tool(q)
        axis = T[:3, 2]  # tool z: from the rim down to the bottom
        bottom = T[:3, 3] + held.tcp_above_bottom_m * axis
        p = pts[k * m:(k + 1) * m] - bottom
        t = np.clip(p @ -axis, 0.0, o.height_m)  # along the object from its bottom
        d = np.linalg.norm(p + t[:, None] * axis, axis=1) - o.width_m / 2.0
        best = min(best, float(np.min(d - radii[k * m:(k + 1) * m])))
    return best


def _pour_room(poses: Sequence[Mat4], held: Held, others: Sequence[SceneObject]) -> float:
    """Smallest horizontal gap between the gripper or the tilted vessel and any other
    object tall enough to be met, along a pour path (metres; bigger is better)."""
    room = math.inf
    for T in poses:
        R, p = T[:3, :3], T[:3, 3]
        centre = p + R @ np.array([0.0, 0.0, held.tcp_above_bottom_m - held.obj.height_m / 2])
        for pt in (p, centre, p + R @ np.array([0.0, 0.0, held.tcp_above_bottom_m])):
            for o in others:
                if o.top_z < pt[2] - 0.06:
                    continue
                gap = math.hypot(pt[0] - o.position[0], pt[1] - o.position[1]) \
                    - 0.6 * o.width_m - held.obj.width_m / 2
                room = min(room, gap)
    return room


def plan_pour(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None:
        raise SkillPlanningError("pour needs a container in the gripper")
    target = _obj(state, call, "target")
    held = state.held
    angle_deg = call.arg("angle_deg")
    angle = math.radians(float(angle_deg) if isinstance(angle_deg, int | float) else 90.0)
    hold_v = call.arg("hold_s")
    hold = float(hold_v) if isinstance(hold_v, int | float) else 2.0
    speed = _speed(call)
    chosen: tuple[list[Mat4], list[Primitive]] | None = None
    best_room = -math.inf
    others = state.obstacles(exclude=(target.id,))
    # the arm arrives from where it is now (the IK branch the executor will be on)
    q_ref: npt.NDArray[np.float64] | tuple[float, ...] = Q_HOME
    if T_now is not None:
        now = ik_tool(T_now, Q_HOME)
        q_ref = now.q if now.q is not None else Q_HOME
    # straight over the target first (lifting the whole path); else from nearer the base,
    # lifting only the tilted end (where the wrist is low)
    candidates: list[tuple[float, float, float | None]] = [
        (0.0, lift, None) for lift in POUR_LIFTS_M]
    candidates += [(a, lift, 0.0) for a in POUR_APPROACHES_M for lift in POUR_LIFTS_M]
    obstacles = state.obstacles()
    min_arm = ARM_CLEARANCE_M + ARM_CLEARANCE_MARGIN_M
    # the arrival at the upright start depends on that pose alone: with start_lift_m fixed
    # it is the same for every lift of one (approach, beta), so it is solved once
    arrivals: dict[tuple[float, float],
                   tuple[list[Primitive], npt.NDArray[np.float64] | None, float]] = {}
    for approach, lift, start_lift in candidates:
        for beta_deg in POUR_BETAS_DEG:
            poses = pour_poses(held, target, angle, math.radians(beta_deg), lift_m=lift,
                               approach_m=approach, start_lift_m=start_lift)
            room = _pour_room(poses, held, others)
            if room <= best_room + 0.01:
                continue  # not roomier than the one already chosen: skip the IK
            T0 = poses[0]
            key = (approach, beta_deg)
            cached = arrivals.get(key) if start_lift is not None else None
            if cached is None:
                # arrive no lower than the upright start: lower, the vessel would swing
                # into the target from the side on its way up
                transit, _ = _transit(state, T_now, (T0[0, 3], T0[1, 3]),
                                      math.atan2(T0[1, 0], T0[0, 0]), speed,
                                      exclude=(target.id,), arrive_z=float(T0[2, 3]))
                # the joints the executor will have at the upright pose, solved as the
                # robot and the verifier solve the transit (in the arm's configuration)
                q_start, tilt = _joints_after([*transit, Move("line", (T0,), speed)], q_ref)
                # the upright start is the first of the joints the clearances below are
                # taken over: where it fails them already (with a hair of margin for
                # rounding), no tilt need be solved from it
                if q_start is not None and (
                        arm_clearance([q_start], obstacles) < min_arm - 1e-9
                        or held_clearance([q_start], held) < HELD_CLEARANCE_M - 1e-9):
                    q_start = None
                cached = (transit, q_start, tilt)
                if start_lift is not None:
                    arrivals[key] = cached
            transit, q_start, tilt = cached
            if tilt > POUR_CARRY_TILT_RAD:
                continue  # the transit would tip the vessel over before the pour
            tilt_qs = None if q_start is None else _line_path(poses[1:], q_start)
            if tilt_qs is None:
                continue
            # the clearances below are minima over tilt and back together: where the tilt
            # alone already fails them (with a hair of margin for rounding), the way back
            # need not be solved
            if arm_clearance(list(tilt_qs[::2]), obstacles) < min_arm - 1e-9:
                continue
            if held_clearance(list(tilt_qs[::2]), held) < HELD_CLEARANCE_M - 1e-9:
                continue
            back_qs = _line_path(poses[-2::-1], tilt_qs[-1])
            if back_qs is None:
                continue
            qs = np.concatenate([tilt_qs, back_qs])
            # the verifier's rule: the arm links keep ARM_CLEARANCE_M from every object
            if arm_clearance(qs[::2], obstacles) < min_arm:
                continue
            if held_clearance(qs[::2], held) < HELD_CLEARANCE_M:
                continue  # the tilted vessel would hit the arm itself
            chosen, best_room = (list(poses), list(transit)), room
            if room >= 0.08:
                break
        if chosen is not None:
            break
    if chosen is None:
        raise SkillPlanningError(f"the arm cannot tilt {held.obj.id} to "
                                 f"{math.degrees(angle):.0f} degrees over {target.id}")
    poses, prims = chosen
    T0 = poses[0]
    allowed = frozenset([held.obj.id])
    tilt_speed = min(speed, 0.08)
    prims += [
        Move("line", (T0,), min(speed, APPROACH_SPEED_M_S), allowed, "over the target"),
        Move("line", tuple(poses[1:]), tilt_speed, allowed, "tilt"),
        Pause(hold, "pour"),
        Move("line", tuple(poses[-2::-1]), tilt_speed, allowed, "upright"),
    ]
    return SkillPlan(call, tuple(prims), state, frozenset([target.id, held.obj.id]),
                     {"source": held.obj.id, "target": target.id,
                      "angle_deg": math.degrees(angle)})


def plan_push(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is not None:
        raise SkillPlanningError(f"push needs an empty gripper; it holds {state.held.obj.id}")
    o = _obj(state, call, "object")
    speed = min(_speed(call), 0.08)
    p = np.array(o.position[:2])
    r_obj = o.width_m / 2.0 if o.cls not in ("towel", "rubbish") else o.width_m / 2.0
    near_id = call.arg("near")
    direction = call.arg("direction")
    if isinstance(near_id, str):
        near = _obj(state, call, "near")
        to = np.array(near.position[:2]) - p
        dist = float(np.linalg.norm(to))
        if dist < 1e-6:
            raise SkillPlanningError(f"{o.id} is already at {near.id}")
        u = to / dist
        gap = 0.03
        travel = dist - (r_obj + near.width_m / 2.0 + gap)
        if travel <= 0.005:
            travel = 0.0
        goal_desc: dict[str, object] = {"near": near.id, "gap_m": gap}
    elif isinstance(direction, str) and direction in DIRECTION_VECTORS:
        u = np.array(DIRECTION_VECTORS[direction])
        d = call.arg("distance_m")
        travel = float(d) if isinstance(d, int | float) else 0.10
        goal_desc = {"direction": direction, "distance_m": travel}
    else:
        raise SkillPlanningError("push needs a direction or an object to push it near")
    pad = 0.013  # the closed pads lead the (thinner) palm along the tool x axis
    start = p - u * (r_obj + pad + 0.025)
    end = start + u * (0.025 + travel)
    z = max(o.bottom_z + TIP_BELOW_TCP + 0.003, min(o.position[2], o.bottom_z + 0.03))
    # the closed pads' front faces push: tool x along u (or -u: the gripper is symmetric)
    yaw_a = math.atan2(u[1], u[0])
    radial = radial_yaw(*start)
    yaw = min((yaw_a, yaw_a + math.pi, yaw_a - math.pi),
              key=lambda a: abs(math.remainder(a - radial, 2 * math.pi)))
    prims, z_t = _transit(state, T_now, start, yaw, speed)
    target = frozenset([o.id])
    z_pre = o.top_z + APPROACH_ABOVE_M + TIP_BELOW_TCP
    back = end - u * 0.02
    prims += [
        Grip(0.0, None, frozenset(), "close"),
        Move("line", (_at(start, max(z_pre, z + 0.02), yaw),), speed, frozenset(), "approach"),
        Move("line", (_at(start, z, yaw),), min(speed, APPROACH_SPEED_M_S), frozenset(),
             "lower behind"),
        Move("line", (_at(end, z, yaw),), min(speed, 0.05), target, "push"),
        Move("line", (_at(back, z, yaw),), speed, target, "back off"),
    ]
    new_xy = p + u * travel
    moved = _moved(o, new_xy, o.bottom_z)
    after = PlanState(_with_object(state.scene, moved, None), None)
    z_up = transit_z(after, [tuple(back)])
    prims.append(Move("line", (_at(back, max(z_up, z_pre), yaw),), speed, frozenset(), "lift"))
    expect: dict[str, object] = {"object": o.id, "from": tuple(p), "to": tuple(new_xy)}
    expect.update(goal_desc)
    return SkillPlan(call, tuple(prims), after, target, expect)


def plan_wipe(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    if state.held is None or state.held.obj.cls != "towel":
        raise SkillPlanningError("wipe needs the towel in the gripper")
    held = state.held
    passes_v = call.arg("passes")
    passes = int(passes_v) if isinstance(passes_v, int | float) else 3
    area_id = call.arg("area")
    if isinstance(area_id, str):
        area = _obj(state, call, "area")
        centre = (area.position[0], area.position[1])
        surface = area.top_z
        amp = max(WIPE_AMPLITUDE_M, area.width_m / 2.0 - 0.05)
        exclude: tuple[str, ...] = (area.id,)
        targets = frozenset([area.id])
    else:
        # the table: where the towel lay (there is room around it), else a free spot
        spots = [(held.picked_from[0], held.picked_from[1])]
        spots += [(r * math.cos(math.radians(a)), r * math.sin(math.radians(a)))
                  for r in (0.3, 0.26, 0.34) for a in range(-60, 61, 10)]
        centre = spots[0]
        surface = 0.0
        amp = WIPE_AMPLITUDE_M
        exclude = ()
        targets = frozenset()
    speed = min(_speed(call), 0.12)
    yaw = radial_yaw(*centre)
    radial = np.array([math.cos(yaw), math.sin(yaw)])  # strokes along the towel's long side
    z = surface + held.tcp_above_bottom_m
    prims, z_t = _transit(state, T_now, centre, yaw, speed, exclude=exclude)
    allowed = targets | {held.obj.id}
    c = np.array(centre)
    stroke: list[Mat4] = [_at(c + radial * amp, z, yaw)]
    for k in range(passes):
        sign = -1.0 if k % 2 == 0 else 1.0
        stroke.append(_at(c + sign * radial * amp, z, yaw))
    stroke.append(_at(c, z, yaw))
    prims += [
        Move("line", (_at(c, z + 0.01, yaw),), min(speed, APPROACH_SPEED_M_S), allowed,
             "lower the towel"),
        Move("line", tuple(stroke), speed, allowed, "wipe"),
    ]
    z_up = transit_z(state, [centre])
    prims.append(Move("line", (_at(c, z_up, yaw),), speed, allowed, "lift"))
    return SkillPlan(call, tuple(prims), state, allowed,
                     {"towel": held.obj.id, "centre": (float(c[0]), float(c[1])),
                      "amplitude_m": amp, "passes": passes, "surface_z": surface})


Planner = Callable[[SkillCall, PlanState, "Mat4 | None"], SkillPlan]

SKILL_PLANNERS: dict[str, Planner] = {
    "home": plan_home,
    "pick": plan_pick,
    "place": plan_place,
    "put_down": plan_put_down,
    "pour": plan_pour,
    "push": plan_push,
    "wipe": plan_wipe,
    "throw": plan_throw,
    "hand_over": plan_hand_over,
}


def plan_skill(call: SkillCall, state: PlanState, T_now: Mat4 | None) -> SkillPlan:
    """The primitives for one skill call, and the symbolic state after it."""
    try:
        planner = SKILL_PLANNERS[call.skill]
    except KeyError:
        raise SkillPlanningError(f"no skill {call.skill!r}; skills are: "
                                 f"{', '.join(sorted(SKILL_PLANNERS))}") from None
    return planner(call, state, T_now)


def plan_program(steps: Sequence[SkillCall], scene: SceneState, T_now: Mat4 | None = None,
                 held: Held | None = None) -> list[SkillPlan]:
    """Plan every step in sequence on the symbolic state."""
    state = PlanState(scene, held)
    if held is None and scene.holding is not None:
        o = scene.get(scene.holding)
        if o is not None:
            state = PlanState(scene, Held(o, grasp_tcp_height(o) - o.bottom_z, o.position))
    plans = []
    T = T_now
    for call in steps:
        plan = plan_skill(call, state, T)
        plans.append(plan)
        state = plan.after
        last = [p for p in plan.primitives if isinstance(p, Move)]
        if last:
            T = last[-1].poses[-1]
    return plans
