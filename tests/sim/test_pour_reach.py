"""Pours the sequential paper tasks need: a far target, the vessel kept off the arm itself.

The layouts are the paper bench's seeded random ones where the pour used to be refused
(seed 2: the bottle over a cup 0.44 m out) or tipped the bottle into the upper arm
(seed 18: a cup 0.25 m from the base)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nmm_hri.messages import SkillCall
from nmm_hri.motion import skills
from nmm_hri.robot.kinematics import Q_HOME, fk_tool, ik_tool
from nmm_hri.sim import outcomes as oc
from nmm_hri.sim.world import SimWorld

from .test_skills import program, run


def _held_bottle(seed: int) -> tuple[skills.PlanState, np.ndarray]:
    w = SimWorld("random", seed)
    scene = w.scene_state()
    w.close()
    pick = skills.plan_skill(SkillCall("pick", (("object", "bottle"),)),
                             skills.PlanState(scene), fk_tool(Q_HOME))
    last = [p for p in pick.primitives if isinstance(p, skills.Move)][-1].poses[-1]
    return pick.after, last


def _pour(state: skills.PlanState, T: np.ndarray, target: str) -> skills.SkillPlan:
    return skills.plan_skill(SkillCall("pour", (("target", target), ("angle_deg", 90.0))),
                             state, T)


def test_far_target_upright_start_is_out_of_reach_but_the_approach_is_not() -> None:
    state, _ = _held_bottle(2)
    assert state.held is not None
    cup = state.scene.get("cup_blue")
    assert cup is not None and math.hypot(*cup.position[:2]) > 0.43
    beta = math.radians(180.0)
    straight = skills.pour_poses(state.held, cup, math.radians(90.0), beta)
    assert ik_tool(straight[0], Q_HOME).q is None  # why it used to be refused
    near = skills.pour_poses(state.held, cup, math.radians(90.0), beta, approach_m=0.04)
    assert all(ik_tool(T, Q_HOME).q is not None for T in near)
    # the lip slides back before any water leaves: from 30 degrees on the path is the same
    for a, b in zip(near[4:], straight[4:], strict=True):
        assert np.allclose(a, b)
    assert math.hypot(*near[0][:2, 3]) < math.hypot(*straight[0][:2, 3]) - 0.03


def test_far_target_pour_is_planned_and_arrives_above_the_target() -> None:
    state, T = _held_bottle(2)
    plan = _pour(state, T, "cup_blue")
    moves = [p for p in plan.primitives if isinstance(p, skills.Move)]
    transit = next(p for p in moves if p.label == "transit")
    start = next(p for p in moves if p.label == "over the target")
    # the vessel never comes up at the target from below its upright start
    assert transit.poses[-1][2, 3] >= start.poses[-1][2, 3] - 1e-9
    tilt = next(p for p in moves if p.label == "tilt")
    assert math.degrees(math.acos(-tilt.poses[-1][2, 2])) == pytest.approx(90.0, abs=0.5)


def test_held_clearance_sees_the_vessel_in_the_arm() -> None:
    state, T = _held_bottle(18)
    assert state.held is not None
    cup = state.scene.get("cup_blue")
    assert cup is not None
    q = ik_tool(T, Q_HOME).q
    assert q is not None
    assert skills.held_clearance([q], state.held) > 0.05  # upright after the pick: clear
    # some tool yaws straight over the near cup tip the bottle's bottom into the upper arm
    worst = math.inf
    for beta in skills.POUR_BETAS_DEG:
        qs = [q]
        for P in skills.pour_poses(state.held, cup, math.radians(90.0), math.radians(beta)):
            res = ik_tool(P, qs[-1])
            if res.q is not None:
                qs.append(res.q)
        worst = min(worst, skills.held_clearance(qs, state.held))
    assert worst < 0.0
    plan = _pour(state, T, "cup_blue")
    tilt = next(p for p in plan.primitives
                if isinstance(p, skills.Move) and p.label == "tilt")
    q_end = ik_tool(tilt.poses[-1], q).q
    assert q_end is not None
    assert skills.held_clearance([q_end], state.held) >= skills.HELD_CLEARANCE_M


@pytest.mark.parametrize("seed", [2, 18])
def test_bottle_pours_into_the_cup_physically(seed: int) -> None:
    w = SimWorld("random", seed)
    before = oc.water_inside(w, "bottle", "bottle")
    run(w, program(("pick", {"object": "bottle"}),
                   ("pour", {"target": "cup_blue", "angle_deg": 90.0}),
                   ("put_down", {})))
    out = oc.judge_pour(w, "bottle", "cup_blue", before)
    assert out.ok, out.reason
    assert w.upright("bottle") and w.upright("cup_blue")
