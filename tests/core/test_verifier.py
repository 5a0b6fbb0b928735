import pytest

from nmm_hri.messages import (
    ActionProgram,
    SceneObject,
    SceneState,
    SkillCall,
    Verdict,
    VerificationReport,
    VerifiedProgram,
)
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier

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
