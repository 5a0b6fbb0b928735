import pytest

from nmm_hri.messages import (
    ActionProgram,
    SceneObject,
    SceneState,
    SkillCall,
    Verdict,
    VerificationReport,
)
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier
from nmm_hri.verify.verified import VerifiedProgram

SCENE = default_scene()


def program(*steps: tuple[str, dict]) -> ActionProgram:
    return ActionProgram(tuple(SkillCall(s, tuple(a.items())) for s, a in steps))


def verify(p: ActionProgram, scene: SceneState = SCENE):
    return Verifier().verify(p, scene)


def test_a_good_program_is_verified() -> None:
    report, verified = verify(program(("pick", {"object": "cup_red"}),
                                      ("pour", {"target": "bowl_green", "angle_deg": 90.0})))
    assert report.verdict is Verdict.OK and verified is not None


@pytest.mark.parametrize("steps,phrase", [
    ((("fly", {}),), "not a skill"),
    ((("pick", {"object": "cup_purple"}),), "not on the table"),
    ((("pick", {}),), "needs object"),
    ((("pick", {"object": "cup_red", "force": 3}),), "unknown argument"),
    ((("pick", {"object": "cup_red"}), ("pour", {"target": "bowl_green", "angle_deg": 200})),
     "between 0 and 180"),
    ((("pick", {"object": "cup_red"}), ("pour", {"target": "bowl_green", "angle_deg": "90"})),
     "must be a number"),
    ((("pour", {"target": "bowl_green", "angle_deg": 90}),), "holds nothing"),
    ((("pick", {"object": "cup_red"}), ("pick", {"object": "cup_blue"})), "still holds"),
    ((("pick", {"object": "rubbish"}), ("pour", {"target": "bowl_green", "angle_deg": 90})),
     "nothing can be poured"),
    ((("pick", {"object": "cup_red"}), ("pour", {"target": "plate", "angle_deg": 90})),
     "cannot be poured into"),
    ((("pick", {"object": "cup_red"}), ("home", {"speed": 2.0})), "between 0.01 and 0.25"),
    ((("pick", {"object": "cup_red"}), ("wipe", {})), "needs the towel"),
    ((("pick", {"object": "bin"}),), "cannot be picked"),
    ((("pick", {"object": "cup_red"}), ("throw", {"bin": "bowl_green"})), "not a bin"),
    ((("pick", {"object": "cup_red"}), ("place", {"target": "cup_red"})), "into itself"),
])
def test_bad_programs_are_rejected_with_a_reason(steps, phrase: str) -> None:
    report, verified = verify(program(*steps))
    assert verified is None
    assert report.verdict is Verdict.REJECTED
    assert phrase in report.reason


def test_workspace_limit() -> None:
    far = SceneObject("cup_far", "cup", "red", (0.9, 0.0, 0.05), 0.09, 0.07, True)
    scene = SceneState((*SCENE.objects, far))
    report, verified = verify(program(("pick", {"object": "cup_far"})), scene)
    assert verified is None and "outside the arm's workspace" in report.reason


def test_empty_program_asks() -> None:
    report, verified = verify(ActionProgram(()))
    assert verified is None and report.verdict is Verdict.CLARIFY


def test_only_the_verifier_makes_a_verified_program() -> None:
    with pytest.raises(TypeError):
        VerifiedProgram(ActionProgram(()), VerificationReport(Verdict.OK, ""), frozenset())


def test_extra_checks_plug_in_and_a_crashing_check_fails_closed() -> None:
    def crashing(p, s):
        raise RuntimeError("boom")

    report, verified = Verifier(extra_checks=[crashing]).verify(
        program(("home", {})), SCENE)
    assert verified is None and "could not run" in report.reason


def _moved(scene: SceneState, object_id: str, dy: float) -> SceneState:
    import dataclasses

    return SceneState(tuple(
        dataclasses.replace(o, position=(o.position[0], o.position[1] + dy, o.position[2]))
        if o.id == object_id else o for o in scene.objects), scene.holding)


def test_a_plan_cache_plans_a_program_once_per_scene_and_joints() -> None:
    from nmm_hri.motion.plans import PlanCache
    from nmm_hri.robot.kinematics import Q_HOME

    q = [list(Q_HOME)]
    cache = PlanCache(joints=lambda: q[0])
    p = program(("pick", {"object": "cup_red"}))
    first = cache.get(p, SCENE)
    assert first.plans is not None and cache.plans_made == 1
    assert cache.get(program(("pick", {"object": "cup_red"})), SCENE) is first  # equal: kept
    assert cache.get(p, _moved(SCENE, "cup_red", 0.01)) is not first
    q[0] = [v + 0.1 for v in Q_HOME]
    assert cache.get(p, SCENE) is not first and cache.plans_made == 3
    bad = cache.get(program(("pick", {"object": "no_such_cup"})), SCENE)
    assert bad.plans is None and "no_such_cup" in bad.error
    with pytest.raises(ValueError, match="size"):
        PlanCache(size=0)


def test_a_passed_program_carries_the_plans_it_was_checked_on() -> None:
    import dataclasses

    from nmm_hri.motion.plans import PlanCache

    cache = PlanCache()
    verifier = Verifier(plans=cache)
    _, verified = verifier.verify(program(("pick", {"object": "cup_red"})), SCENE)
    assert verified is not None
    kept = verified.plan
    assert kept is not None and kept.plans is not None and kept.program == verified.program
    assert kept is cache.get(verified.program, SCENE)  # the checks' own plan, not a new one
    _, other = Verifier().verify(program(("pick", {"object": "cup_red"})), SCENE)
    assert other is not None and other.plan is None  # a verifier that plans nothing
    _, failed = verifier.verify(program(("pick", {"object": "plate_9"})), SCENE)
    assert failed is None
    # the plans are sealed with the program: swapping them in breaks the seal
    _, second = verifier.verify(program(("pick", {"object": "cup_blue"})), SCENE)
    assert second is not None and second.plan is not None
    with pytest.raises(TypeError, match="only be made by"):
        dataclasses.replace(verified, plan=second.plan)


def test_scene_and_tool_drift_beyond_the_tolerances() -> None:
    import numpy as np

    from nmm_hri.motion.plans import POSITION_TOLERANCE_M, scene_moved, tool_moved

    assert scene_moved(SCENE, SCENE) == ""
    assert scene_moved(SCENE, _moved(SCENE, "cup_red", POSITION_TOLERANCE_M / 2)) == ""
    assert "cup_red moved" in scene_moved(SCENE, _moved(SCENE, "cup_red", 0.02))
    assert scene_moved(SCENE, _moved(SCENE, "cup_red", 0.02), ignore=("cup_red",)) == ""
    assert "holds cup_red" in scene_moved(SCENE, SceneState(SCENE.objects, "cup_red"))
    fewer = SceneState(tuple(o for o in SCENE.objects if o.id != "plate"))
    assert "plate gone" in scene_moved(SCENE, fewer)
    T = np.eye(4)
    near = T.copy()
    near[0, 3] = 0.001
    far = T.copy()
    far[0, 3] = 0.02
    assert tool_moved(T, near) == "" and "cm from where" in tool_moved(T, far)
    turned = T.copy()
    turned[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    assert "turned 90" in tool_moved(T, turned)
