"""One motion plan per (program, scene, start joints), shared by everything that needs it.

The speed cap near the hands, the person checks, the simulator checks and the executor all
need the same skill plans. Planning a pour program takes 0.2-1 s, so they share a
PlanCache: the verifier's checks plan a program once, and the executor runs the very plans
that were verified (they travel in VerifiedProgram.plan) instead of planning again.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import ActionProgram, SceneState
from nmm_hri.motion.skills import SkillPlan, SkillPlanningError, plan_program
from nmm_hri.robot.kinematics import fk_tool

JointsSource = Callable[[], Sequence[float]]

# The scene may differ this much from the one a plan was made in and the plan still holds:
# well inside the arm links' 1 cm clearance margin and the gripper's 2.5 cm opening margin,
# and above perception's millimetre jitter.
POSITION_TOLERANCE_M = 0.005
SIZE_TOLERANCE_M = 0.005
TOOL_TOLERANCE_M = 0.003  # the tool may be this far from where the plan starts
TOOL_TOLERANCE_RAD = 0.02


@dataclass(frozen=True)
class ProgramPlan:
    """The skill plans of a program from a scene and start joints, or why it cannot be
    planned (plans None, error says why)."""

    program: ActionProgram
    scene: SceneState
    q0: tuple[float, ...] | None  # None: planned without a start pose
    plans: tuple[SkillPlan, ...] | None  # one per step
    error: str = ""


class PlanCache:
    """Plans programs with motion.skills.plan_program, remembering the last few.

    joints() gives the arm's joints now (the start of the plan); without it the plan starts
    from no particular pose, as motion.skills.plan_program(T_now=None) does."""

    def __init__(self, joints: JointsSource | None = None, size: int = 4) -> None:
        if size < 1:
            raise ValueError(f"PlanCache size must be >= 1, got {size}")
        self.joints = joints
        self.size = size
        self._entries: list[ProgramPlan] = []
        self.plans_made = 0  # how many times a program was actually planned

    def q_now(self) -> tuple[float, ...] | None:
        if self.joints is None:
            return None
        return tuple(round(float(v), 9) for v in self.joints())

    def get(self, program: ActionProgram, scene: SceneState,
            q0: npt.ArrayLike | None = None) -> ProgramPlan:
        """The plan of program in scene from joints q0 (default: joints() now)."""
        q = self.q_now() if q0 is None else tuple(
            round(float(v), 9) for v in np.asarray(q0, dtype=float).ravel())
        for entry in self._entries:
            if entry.q0 == q and (entry.program is program or entry.program == program) \
                    and (entry.scene is scene or entry.scene == scene):
                return entry
        entry = self._plan(program, scene, q)
        self._entries = [entry, *self._entries[: self.size - 1]]
        return entry

    def _plan(self, program: ActionProgram, scene: SceneState,
              q: tuple[float, ...] | None) -> ProgramPlan:
        self.plans_made += 1
        try:
            plans = plan_program(program.steps, scene,
                                 fk_tool(np.asarray(q)) if q is not None else None)
        except (SkillPlanningError, KeyError, ValueError, TypeError) as exc:
            return ProgramPlan(program, scene, q, None, str(exc))
        return ProgramPlan(program, scene, q, tuple(plans))


def scene_moved(expected: SceneState, now: SceneState, ignore: Sequence[str] = ()) -> str:
    """Why `now` is not the scene `expected` (an object gone, new, moved or resized beyond
    the tolerances; another object held), or "" when it is. ignore: object ids not compared
    (what the gripper holds moves with it)."""
    if expected.holding != now.holding:
        return f"the gripper holds {now.holding or 'nothing'}, not {expected.holding or 'nothing'}"
    want = {o.id: o for o in expected.objects}
    have = {o.id: o for o in now.objects}
    if want.keys() != have.keys():
        gone = sorted(want.keys() - have.keys())
        new = sorted(have.keys() - want.keys())
        return "objects changed: " + ", ".join(
            [*(f"{i} gone" for i in gone), *(f"{i} new" for i in new)])
    for oid, a in want.items():
        if oid in ignore:
            continue
        b = have[oid]
        d = math.dist(a.position, b.position)
        if d > POSITION_TOLERANCE_M:
            return f"{oid} moved {d * 100:.1f} cm"
        if abs(a.height_m - b.height_m) > SIZE_TOLERANCE_M \
                or abs(a.width_m - b.width_m) > SIZE_TOLERANCE_M:
            return f"{oid} changed size"
    return ""


def tool_moved(expected_T: object, now_T: object) -> str:
    """Why the tool pose now is not the pose a plan starts from, or ""."""
    a, b = np.asarray(expected_T, dtype=float), np.asarray(now_T, dtype=float)
    d = float(np.linalg.norm(a[:3, 3] - b[:3, 3]))
    if d > TOOL_TOLERANCE_M:
        return f"the gripper is {d * 100:.1f} cm from where the plan starts"
    c = (float(np.trace(a[:3, :3].T @ b[:3, :3])) - 1.0) / 2.0
    angle = math.acos(max(-1.0, min(1.0, c)))
    if angle > TOOL_TOLERANCE_RAD:
        return f"the gripper is turned {math.degrees(angle):.1f} degrees from the plan's start"
    return ""
