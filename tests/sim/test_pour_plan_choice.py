"""plan_pour picks the same pour as before it was made faster.

The fixture was recorded with plan_pour as of commit a7bd4cc (before the early rejections,
the shared arrival per (approach, beta) and the stepwise straight-path solve): for seeded
random paper scenes of the four pour tasks, the (approach_m, lift_m, beta_deg) of the pour
it chose (approach_m > 0 starts the upright pose nearer the base with start_lift_m = 0),
or None where it refused. The speed-ups must leave every choice as it was."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from nmm_hri.messages import SceneState, SkillCall
from nmm_hri.motion import skills
from nmm_hri.robot.kinematics import Q_HOME, cartesian_waypoints, fk_tool, solve_waypoints
from nmm_hri.sim.world import SimWorld

TASKS = {
    "pick_cup_pour_cup": ("cup_red", "cup_blue"),
    "pick_cup_pour_bowl_90": ("cup_red", "bowl_green"),
    "add_water_and_pass": ("bottle", "cup_blue"),
    "pour_muesli_add_milk": ("bottle", "bowl_green"),
}

# (task, seed, (approach_m, lift_m, beta_deg) or None: refused)
CHOSEN: list[tuple[str, int, tuple[float, float, float] | None]] = [
    ('pick_cup_pour_cup', 0, (0.0, 0.0, 75.0)),
    ('pick_cup_pour_cup', 1, (0.0, 0.03, 135.0)),
    ('pick_cup_pour_cup', 2, (0.0, 0.03, 120.0)),
    ('pick_cup_pour_cup', 4, (0.0, 0.0, -150.0)),
    ('pick_cup_pour_cup', 8, (0.08, 0.0, 45.0)),
    ('pick_cup_pour_cup', 10, None),
    ('pick_cup_pour_cup', 12, (0.0, 0.0, 30.0)),
    ('pick_cup_pour_cup', 16, (0.0, 0.03, 150.0)),
    ('pick_cup_pour_cup', 18, (0.0, 0.03, 45.0)),
    ('pick_cup_pour_bowl_90', 0, (0.0, 0.03, 75.0)),
    ('pick_cup_pour_bowl_90', 1, (0.0, 0.0, -135.0)),
    ('pick_cup_pour_bowl_90', 5, (0.0, 0.0, -135.0)),
    ('pick_cup_pour_bowl_90', 9, (0.0, 0.06, 165.0)),
    ('pick_cup_pour_bowl_90', 12, (0.0, 0.06, 135.0)),
    ('pick_cup_pour_bowl_90', 13, (0.0, 0.0, -90.0)),
    ('pick_cup_pour_bowl_90', 16, (0.0, 0.03, 165.0)),
    ('pick_cup_pour_bowl_90', 17, (0.0, 0.0, 75.0)),
    ('pick_cup_pour_bowl_90', 18, (0.0, 0.03, 150.0)),
    ('add_water_and_pass', 1, (0.0, 0.03, -90.0)),
    ('add_water_and_pass', 2, (0.04, 0.03, -120.0)),
    ('add_water_and_pass', 6, (0.0, 0.0, 165.0)),
    ('add_water_and_pass', 7, (0.04, 0.0, -120.0)),
    ('add_water_and_pass', 10, (0.04, 0.0, -120.0)),
    ('add_water_and_pass', 14, (0.0, 0.0, -120.0)),
    ('add_water_and_pass', 15, (0.04, 0.0, -120.0)),
    ('add_water_and_pass', 16, (0.0, 0.03, 150.0)),
    ('add_water_and_pass', 18, (0.0, 0.03, 135.0)),
    ('pour_muesli_add_milk', 3, (0.0, 0.0, -135.0)),
    ('pour_muesli_add_milk', 7, (0.0, 0.0, -90.0)),
    ('pour_muesli_add_milk', 9, (0.04, 0.0, -105.0)),
    ('pour_muesli_add_milk', 11, (0.0, 0.0, 30.0)),
    ('pour_muesli_add_milk', 15, (0.0, 0.0, -135.0)),
    ('pour_muesli_add_milk', 16, (0.0, 0.03, 165.0)),
    ('pour_muesli_add_milk', 18, (0.0, 0.03, 150.0)),
    ('pour_muesli_add_milk', 19, (0.0, 0.0, -90.0)),
]


@functools.cache
def _scene(seed: int) -> SceneState:
    w = SimWorld("random", seed)
    try:
        return w.scene_state()
    finally:
        w.close()


def _held(seed: int, source: str) -> tuple[skills.PlanState, np.ndarray]:
    pick = skills.plan_skill(SkillCall("pick", (("object", source),)),
                             skills.PlanState(_scene(seed)), fk_tool(Q_HOME))
    last = [p for p in pick.primitives if isinstance(p, skills.Move)][-1].poses[-1]
    return pick.after, last


@pytest.mark.parametrize(("task", "seed", "chosen"), CHOSEN,
                         ids=[f"{t}-{s}" for t, s, _ in CHOSEN])
def test_plan_pour_chooses_as_before(task: str, seed: int,
                                     chosen: tuple[float, float, float] | None) -> None:
    source, target_id = TASKS[task]
    state, T = _held(seed, source)
    call = SkillCall("pour", (("target", target_id), ("angle_deg", 90.0)))
    if chosen is None:
        with pytest.raises(skills.SkillPlanningError):
            skills.plan_pour(call, state, T)
        return
    plan = skills.plan_pour(call, state, T)
    approach, lift, beta = chosen
    assert state.held is not None
    target = state.scene.get(target_id)
    assert target is not None
    want = skills.pour_poses(state.held, target, math.radians(90.0), math.radians(beta),
                             lift_m=lift, approach_m=approach,
                             start_lift_m=0.0 if approach > 0 else None)
    moves = {p.label: p for p in plan.primitives if isinstance(p, skills.Move)}
    assert np.allclose(moves["over the target"].poses[-1], want[0], atol=1e-9)
    assert len(moves["tilt"].poses) == len(want) - 1
    for got, w in zip(moves["tilt"].poses, want[1:], strict=True):
        assert np.allclose(got, w, atol=1e-9)
    for got, w in zip(moves["upright"].poses, want[-2::-1], strict=True):
        assert np.allclose(got, w, atol=1e-9)
    # the transit arrives over the upright start, no lower than it
    transit = moves["transit"].poses[-1]
    assert np.allclose(transit[:2, 3], want[0][:2, 3], atol=1e-9)
    assert transit[2, 3] >= want[0][2, 3] - 1e-9


def _old_line_path(T_poses: list[np.ndarray], q: np.ndarray) -> np.ndarray | None:
    """_line_path as it was: the whole path by solve_waypoints, then the singularity test."""
    qs, _ = solve_waypoints(cartesian_waypoints(fk_tool(q), T_poses), q)
    if qs is None or float(np.min(np.abs(np.sin(qs[:, 4])))) < skills.POUR_SINGULARITY_SIN:
        return None
    return qs


def test_line_path_solves_exactly_as_solve_waypoints() -> None:
    state, T = _held(2, "bottle")
    assert state.held is not None
    q0 = skills.ik_tool(T, Q_HOME).q
    assert q0 is not None
    outcomes = set()
    for target_id in ("cup_blue", "bowl_green"):
        target = state.scene.get(target_id)
        assert target is not None
        for beta in skills.POUR_BETAS_DEG:
            poses = skills.pour_poses(state.held, target, math.radians(90.0),
                                      math.radians(beta))
            old = _old_line_path(poses, q0)
            new = skills._line_path(poses, q0)
            outcomes.add(old is None)
            if old is None:
                assert new is None
            else:
                assert new is not None and np.array_equal(old, new)
    assert outcomes == {True, False}  # both kinds of path were compared


def test_batched_tool_tilt_is_fk_tool_exactly() -> None:
    rng = np.random.default_rng(3)
    qs = rng.uniform(-math.pi, math.pi, (200, 6))
    down = skills._tool_down_batch(qs)
    assert np.array_equal(down, np.array([fk_tool(q)[2, 2] for q in qs]))
