"""Limits around the person, as verifier checks (``Verifier(extra_checks=[...])``).

Each check is a callable (ActionProgram, SceneState) -> list[CheckResult]. The program is
planned with the executor's own skill planner (``motion.skills.plan_program``) so the
check sees the same tool poses the arm will follow; a program that cannot be planned
fails closed. Where the person is comes from a callable that returns the latest tracked
Skeleton (the simulator's truth, or perception), or None when nobody is tracked.

- :func:`make_hand_speed_check`: near the person's tracked hands (within radius_m of any
  planned tool position) the tool speed must not exceed cap_m_s. Pair with
  :func:`cap_speed_near_hands`, which rewrites a program's speeds to the cap before it is
  verified (it then passes the check instead of being rejected).
- :func:`make_person_clearance_check`: every planned tool position keeps clearance_m from
  every tracked body keypoint (head, shoulders, elbows, wrists, hands).
- :func:`make_tool_box_check`: every planned tool position stays inside a box in the base
  frame (the core workspace check looks at the objects only, not the path between them).

Units: metres, metres per second, base frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.api import SKILLS
from nmm_hri.messages import (
    ActionProgram,
    CheckResult,
    SceneState,
    Skeleton,
    SkillCall,
    Vec3,
    Verdict,
)
from nmm_hri.motion.plans import PlanCache, ProgramPlan
from nmm_hri.motion.skills import (
    DEFAULT_SPEED_M_S,
    Move,
    SkillPlan,
    SkillPlanningError,
    plan_program,
)
from nmm_hri.verify import Check

SkeletonSource = Callable[[], Skeleton | None]
HAND_JOINTS = ("right_wrist", "left_wrist", "right_index", "left_index", "right_hand",
               "left_hand", "right_thumb", "left_thumb", "right_pinky", "left_pinky")
BODY_JOINTS = (*HAND_JOINTS, "nose", "right_eye", "left_eye", "mouth", "right_ear",
               "left_ear", "right_shoulder", "left_shoulder", "right_elbow", "left_elbow")
MIN_CONFIDENCE = 0.3


def tracked_points(skeleton: Skeleton | None, names: Iterable[str] = BODY_JOINTS,
                   min_confidence: float = MIN_CONFIDENCE) -> dict[str, Vec3]:
    """The named keypoints that are finite and confident enough."""
    if skeleton is None:
        return {}
    out: dict[str, Vec3] = {}
    for name in names:
        p = skeleton.joints.get(name)
        if p is None or len(p) != 3 or not all(math.isfinite(float(v)) for v in p):
            continue
        if skeleton.confidence.get(name, 1.0) < min_confidence:
            continue
        out[name] = (float(p[0]), float(p[1]), float(p[2]))
    return out


def _planned_positions(program: ActionProgram, scene: SceneState
                       ) -> list[tuple[int, npt.NDArray[np.float64], list[float]]] | str:
    """Per step: (index, (N, 3) tool positions, the speeds of its moves), or why not."""
    try:
        plans = plan_program(program.steps, scene)
    except (SkillPlanningError, KeyError, ValueError, TypeError) as exc:
        return f"the robot cannot do this: {exc}"  # as reachability says it: one reason
    return _positions(plans)


def _positions(plans: Sequence[SkillPlan]
               ) -> list[tuple[int, npt.NDArray[np.float64], list[float]]]:
    out = []
    for i, plan in enumerate(plans):
        points: list[npt.NDArray[np.float64]] = []
        speeds: list[float] = []
        prev: npt.NDArray[np.float64] | None = points[-1] if points else None
        for prim in plan.primitives:
            if not isinstance(prim, Move):
                continue
            for T in prim.poses:
                p = np.asarray(T, dtype=float)[:3, 3]
                if prev is not None:  # densify straight segments (5 cm)
                    n = max(1, math.ceil(float(np.linalg.norm(p - prev)) / 0.05))
                    points.extend(prev + (p - prev) * (k / n) for k in range(1, n))
                points.append(p)
                prev = p
            speeds.append(float(prim.speed))
        out.append((i, np.array(points).reshape(-1, 3), speeds))
    return out


Planned = list[tuple[int, npt.NDArray[np.float64], list[float]]] | str
PlannedSource = Callable[[ActionProgram, SceneState], Planned]


def planned_with(cache: PlanCache) -> PlannedSource:
    """Tool positions from a shared PlanCache: the plan the simulator checks and the
    executor use too (from the arm's joints now), made once per program and scene."""
    memo: list[tuple[ProgramPlan, Planned]] = []

    def planned(program: ActionProgram, scene: SceneState) -> Planned:
        entry = cache.get(program, scene)
        if memo and memo[0][0] is entry:
            return memo[0][1]
        value: Planned = (f"the robot cannot do this: {entry.error}" if entry.plans is None
                          else _positions(entry.plans))
        memo[:] = [(entry, value)]
        return value

    return planned


def _last_planned() -> PlannedSource:
    """_planned_positions remembering the last (program, scene): the checks of one
    verification (and the speed cap before it) plan the program once."""
    memo: list[tuple[ActionProgram, SceneState, Planned]] = []

    def planned(program: ActionProgram, scene: SceneState) -> Planned:
        if memo and memo[0][0] is program and memo[0][1] is scene:
            return memo[0][2]
        value = _planned_positions(program, scene)
        memo[:] = [(program, scene, value)]
        return value

    return planned


def _nearest(points: npt.NDArray[np.float64], body: dict[str, Vec3]
             ) -> tuple[float, str]:
    best, name = math.inf, ""
    if points.size == 0:
        return best, name
    for joint, p in body.items():
        d = float(np.min(np.linalg.norm(points - np.asarray(p), axis=1)))
        if d < best:
            best, name = d, joint
    return best, name


def _speed_of(call: SkillCall) -> float:
    v = call.arg("speed")
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    return DEFAULT_SPEED_M_S


def make_hand_speed_check(skeleton: SkeletonSource, radius_m: float = 0.25,
                          cap_m_s: float = 0.08,
                          planned: PlannedSource = _planned_positions) -> Check:
    """Near the tracked hands the tool moves at most cap_m_s (default 8 cm/s)."""

    def check_hand_speed(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        hands = tracked_points(skeleton(), HAND_JOINTS)
        if not hands:
            return [CheckResult("hand_speed", True, "no hand tracked")]
        plan = planned(program, scene)
        if isinstance(plan, str):
            return [CheckResult("hand_speed", False, plan)]
        results: list[CheckResult] = []
        for i, points, _ in plan:
            call = program.steps[i]
            d, joint = _nearest(points, hands)
            speed = _speed_of(call)
            if d < radius_m and speed > cap_m_s + 1e-9:
                results.append(CheckResult(
                    "hand_speed", False,
                    f"step {i + 1} ({call.skill}) passes {d * 100:.0f} cm from your "
                    f"{joint.replace('_', ' ')}: near your hands the arm moves at most "
                    f"{cap_m_s * 100:.0f} cm/s, this step asks {speed * 100:.0f} cm/s. "
                    "Say 'slowly', or move your hand away", i))
        return results or [CheckResult("hand_speed", True)]

    return check_hand_speed


def cap_speed_near_hands(program: ActionProgram, scene: SceneState, skeleton: Skeleton | None,
                         radius_m: float = 0.25, cap_m_s: float = 0.08,
                         planned: PlannedSource = _planned_positions) -> ActionProgram:
    """The program with the speed of every step that passes near a hand set to cap_m_s
    (the program itself when no step changes).

    The result is still an unverified ActionProgram: verify it as usual."""
    hands = tracked_points(skeleton, HAND_JOINTS)
    positions = planned(program, scene) if hands else []
    if isinstance(positions, str) or not positions:
        return program
    steps = list(program.steps)
    for i, points, _ in positions:
        call = steps[i]
        spec = SKILLS.get(call.skill)
        if spec is None or spec.arg("speed") is None:
            continue
        if _nearest(points, hands)[0] < radius_m and _speed_of(call) > cap_m_s:
            args = (*((k, v) for k, v in call.args if k != "speed"), ("speed", cap_m_s))
            steps[i] = SkillCall(call.skill, args)
    if tuple(steps) == program.steps:
        return program  # unchanged: its plan (and a PlanCache entry) still holds
    return ActionProgram(tuple(steps), source=program.source)


def make_person_clearance_check(skeleton: SkeletonSource, clearance_m: float = 0.12,
                                when_untracked: Verdict | None = None,
                                planned: PlannedSource = _planned_positions) -> Check:
    """Every planned tool position keeps clearance_m from the person's tracked body.

    when_untracked: None passes when nobody is tracked; Verdict.CLARIFY or REJECTED fails
    (for a setting where the person must be seen before the arm moves)."""

    def check_person_clearance(program: ActionProgram, scene: SceneState
                               ) -> list[CheckResult]:
        body = tracked_points(skeleton(), BODY_JOINTS)
        if not body:
            if when_untracked is None:
                return [CheckResult("person_clearance", True, "no person tracked")]
            return [CheckResult("person_clearance", False, "I cannot see you, so I will not "
                                "move: please stay in view of the camera", None,
                                when_untracked)]
        plan = planned(program, scene)
        if isinstance(plan, str):
            return [CheckResult("person_clearance", False, plan)]
        results: list[CheckResult] = []
        for i, points, _ in plan:
            d, joint = _nearest(points, body)
            if d < clearance_m:
                results.append(CheckResult(
                    "person_clearance", False,
                    f"step {i + 1} ({program.steps[i].skill}) would bring the gripper "
                    f"{d * 100:.0f} cm from your {joint.replace('_', ' ')}; it keeps "
                    f"{clearance_m * 100:.0f} cm away from you", i))
        return results or [CheckResult("person_clearance", True)]

    return check_person_clearance


@dataclass(frozen=True)
class ToolBox:
    """Where the tool centre point may go, base frame (metres)."""

    min_xyz: Vec3 = (-0.50, -0.50, -0.02)
    max_xyz: Vec3 = (0.55, 0.50, 0.50)

    def outside(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        lo, hi = np.asarray(self.min_xyz), np.asarray(self.max_xyz)
        result: npt.NDArray[np.bool_] = np.any((points < lo) | (points > hi), axis=1)
        return result


def make_tool_box_check(box: ToolBox | None = None,
                        planned: PlannedSource = _planned_positions) -> Check:
    box = box or ToolBox()

    def check_tool_box(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        plan = planned(program, scene)
        if isinstance(plan, str):
            return [CheckResult("tool_box", False, plan)]
        results: list[CheckResult] = []
        for i, points, _ in plan:
            if points.size == 0:
                continue
            bad = box.outside(points)
            if bool(np.any(bad)):
                p = points[int(np.argmax(bad))]
                results.append(CheckResult(
                    "tool_box", False,
                    f"step {i + 1} ({program.steps[i].skill}) would take the gripper to "
                    f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m, outside the arm's allowed box",
                    i))
        return results or [CheckResult("tool_box", True)]

    return check_tool_box


def person_checks(skeleton: SkeletonSource, *, hand_radius_m: float = 0.25,
                  hand_cap_m_s: float = 0.08, clearance_m: float = 0.12,
                  box: ToolBox | None = None, plans: PlanCache | None = None
                  ) -> Sequence[Check]:
    """All three, for Verifier(extra_checks=[*sim_checks(world), *person_checks(...)]);
    they plan each program once between them (once with the simulator checks and the
    executor too when all share one PlanCache: plans)."""
    planned = planned_with(plans) if plans is not None else _last_planned()
    return (make_hand_speed_check(skeleton, hand_radius_m, hand_cap_m_s, planned),
            make_person_clearance_check(skeleton, clearance_m, planned=planned),
            make_tool_box_check(box, planned))
