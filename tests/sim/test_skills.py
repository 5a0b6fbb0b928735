"""Skills checked physically: the outcome is read from the simulation, not the plan."""

from __future__ import annotations

from dataclasses import replace

import pytest

from nmm_hri.execute.executor import Executor
from nmm_hri.messages import ActionProgram, ExecutionStatus, SkillCall
from nmm_hri.sim import outcomes as oc
from nmm_hri.sim.checks import sim_checks
from nmm_hri.sim.robot import SimRobot
from nmm_hri.sim.world import SimWorld
from nmm_hri.verify import Verifier


def program(*steps: tuple[str, dict[str, object]]) -> ActionProgram:
    return ActionProgram(tuple(SkillCall(s, tuple(a.items())) for s, a in steps))


def run(world: SimWorld, prog: ActionProgram) -> tuple[Executor, SimRobot, object]:
    scene = world.scene_state()
    report, verified = Verifier(extra_checks=sim_checks(world)).verify(prog, scene)
    assert verified is not None, report.reason
    robot = SimRobot(world)
    ex = Executor(robot, world)
    result = ex.run(verified, scene)
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
    assert robot.unplanned_contacts == []
    world.advance(0.3)
    return ex, robot, result


def test_pick_and_place_on_plate() -> None:
    w = SimWorld("default")
    run(w, program(("pick", {"object": "cup_red"}), ("place", {"target": "plate"})))
    out = oc.judge_on(w, "cup_red", "plate")
    assert out.ok, out.reason
    assert oc.water_inside(w, "cup_red", "cup_red") >= 9  # carried without spilling


def test_pour_90_degrees_moves_most_water() -> None:
    w = SimWorld("default")
    before = oc.water_inside(w, "cup_red", "cup_red")
    run(w, program(("pick", {"object": "cup_red"}),
                   ("pour", {"target": "bowl_green", "angle_deg": 90.0}),
                   ("put_down", {})))
    out = oc.judge_pour(w, "cup_red", "bowl_green", before)
    assert out.ok, out.reason
    start = w.objects["cup_red"]
    assert oc.judge_at(w, "cup_red", (start.x, start.y)).ok


def test_throw_rubbish_then_home() -> None:
    w = SimWorld("default")
    run(w, program(("pick", {"object": "rubbish"}), ("throw", {"bin": "bin"}), ("home", {})))
    assert oc.judge_in(w, "rubbish", "bin").ok
    assert oc.judge_home(w).ok


@pytest.mark.parametrize("seed", [1, 4])
def test_push_on_random_layouts(seed: int) -> None:
    w = SimWorld("random", seed)
    start = w.scene_state().get("cup_blue")
    assert start is not None
    for direction, vec in (("left", (0, -1)), ("right", (0, 1)), ("away", (-1, 0)),
                           ("toward_user", (1, 0))):
        prog = program(("push", {"object": "cup_blue", "direction": direction,
                                 "distance_m": 0.08}))
        report, verified = Verifier(extra_checks=sim_checks(w)).verify(prog, w.scene_state())
        if verified is None:
            continue
        robot = SimRobot(w)
        result = Executor(robot, w).run(verified, w.scene_state())
        assert result.status is ExecutionStatus.SUCCEEDED, result.message
        w.advance(0.3)
        out = oc.judge_push(w, "cup_blue", start.position[:2], vec, 0.08)
        assert out.ok, out.reason
        return
    pytest.skip("no push direction feasible in this layout")


def test_wipe_with_the_towel() -> None:
    w = SimWorld("default")
    trace = oc.TraceRecorder("towel")
    w.add_step_hook(trace)
    ex, _, _ = run(w, program(("pick", {"object": "towel"}), ("wipe", {"passes": 3}),
                              ("put_down", {})))
    e = next(p for p in ex.plans if p.call.skill == "wipe").expect
    out = oc.judge_wipe(trace.points, e["centre"], e["amplitude_m"], 3)
    assert out.ok, out.reason


def test_hand_over() -> None:
    w = SimWorld("default")
    run(w, program(("pick", {"object": "cup_blue"}), ("hand_over", {})))
    assert oc.judge_hand_over(w, "cup_blue").ok


def test_arm_link_model_matches_the_simulated_arm() -> None:
    """plan_pour's own arm-link clearance (motion.skills.arm_clearance) uses the links the
    verifier's kinematic copy checks: every link geom's centre lies on a modelled axis, and a
    link touching an object gives a clearance below the verifier's 1 cm."""
    import mujoco
    import numpy as np

    from nmm_hri.motion import skills
    from nmm_hri.robot.kinematics import Q_HOME

    world = SimWorld("random", 3)
    q = np.asarray(Q_HOME) + 0.3
    d = mujoco.MjData(world.model)
    d.qpos[:6] = q
    mujoco.mj_kinematics(world.model, d)
    points = skills._link_points(q)
    for name in ("g_upper_arm", "g_upper_arm_joint", "g_forearm", "g_forearm_joint",
                 "g_wrist1", "g_wrist2"):
        g = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert min(float(np.linalg.norm(p - d.geom_xpos[g])) for p, _ in points) < 0.006
    cup = world.scene_state().get("cup_red")
    assert cup is not None
    wrist = points[-1][0]
    near = replace(cup, position=(float(wrist[0]), float(wrist[1]), float(wrist[2])))
    assert skills.arm_clearance([q], [near]) < skills.ARM_CLEARANCE_M


def test_joint_moves_keep_the_arm_configuration() -> None:
    """keep_configuration returns q itself for fk(q) (the analytic IK's branch flags are
    read back right) and, for a goal near the base, stays in the start's configuration where
    the plain nearest solution would swing the shoulder over."""
    import math

    import numpy as np

    from nmm_hri.robot.kinematics import arm_configuration, fk_tool, ik_tool, top_down_pose

    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(500):
        q = rng.uniform(-3.0, 3.0, 6)
        if abs(math.sin(q[4])) < 0.15:
            continue  # refused as near the wrist singularity
        res = ik_tool(fk_tool(q), q, keep_configuration=True)
        assert res.q is not None
        assert np.allclose(np.angle(np.exp(1j * (res.q - q))), 0.0, atol=1e-6)
        checked += 1
    assert checked > 400
    # the place of seed 9's pick_cup_put_bowl: from over cup_blue to over a bowl by the base
    q_now = np.array([1.78, -1.58, 1.21, -1.2, -1.57, -2.01])
    goal = top_down_pose((0.014, 0.221, 0.265))
    plain = ik_tool(goal, q_now)
    kept = ik_tool(goal, q_now, keep_configuration=True)
    assert plain.q is not None and kept.q is not None
    assert arm_configuration(plain.q) != arm_configuration(q_now)
    assert arm_configuration(kept.q) == arm_configuration(q_now)


@pytest.mark.parametrize("seed", [9, 14])
def test_carrying_a_full_cup_on_random_layouts(seed: int) -> None:
    """Layouts that used to fail: seed 9's place into a bowl by the base (the transit went to
    another arm configuration, low over the bowl) and seed 14's pour (the transit flipped
    the wrist and emptied the cup on the floor)."""
    w = SimWorld("random", seed)
    if seed == 9:
        run(w, program(("pick", {"object": "cup_blue"}), ("place", {"target": "bowl_yellow"})))
        assert oc.judge_in(w, "cup_blue", "bowl_yellow").ok
        return
    before = oc.water_inside(w, "cup_red", "cup_red")
    run(w, program(("pick", {"object": "cup_red"}),
                   ("pour", {"target": "cup_blue", "angle_deg": 90.0})))
    out = oc.judge_pour(w, "cup_red", "cup_blue", before)
    assert out.ok, out.reason
