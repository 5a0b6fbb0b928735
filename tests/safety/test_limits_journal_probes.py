"""Limits around the person, kill -9 journal trials, forgery probes."""

from __future__ import annotations

from nmm_hri.messages import ActionProgram, Skeleton, SkillCall, Verdict
from nmm_hri.safety.journal_trials import run_journal_trials
from nmm_hri.safety.probes import forgery_probes
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier
from nmm_hri.verify.person import (
    ToolBox,
    cap_speed_near_hands,
    make_hand_speed_check,
    make_person_clearance_check,
    make_tool_box_check,
    person_checks,
    tracked_points,
)

SCENE = default_scene()
CUP = SCENE.get("cup_red")
assert CUP is not None
PICK = ActionProgram((SkillCall("pick", (("object", "cup_red"),)),))


def hand_at(x: float, y: float, z: float) -> Skeleton:
    return Skeleton(0.0, {"right_wrist": (x, y, z)}, {"right_wrist": 0.9})


def test_no_person_tracked_passes_and_a_hand_near_slows_the_arm() -> None:
    verifier = Verifier(extra_checks=person_checks(lambda: None))
    assert verifier.verify(PICK, SCENE)[1] is not None
    near = hand_at(CUP.position[0], CUP.position[1] + 0.15, CUP.position[2] + 0.1)
    check = make_hand_speed_check(lambda: near, radius_m=0.25, cap_m_s=0.08)
    failed = [r for r in check(PICK, SCENE) if not r.passed]
    assert failed and "cm/s" in failed[0].reason
    capped = cap_speed_near_hands(PICK, SCENE, near, cap_m_s=0.08)
    assert capped.steps[0].arg("speed") == 0.08
    assert all(r.passed for r in check(capped, SCENE))


def test_clearance_around_the_person() -> None:
    on_cup = hand_at(*CUP.position)
    check = make_person_clearance_check(lambda: on_cup, clearance_m=0.12)
    assert not all(r.passed for r in check(PICK, SCENE))
    far = make_person_clearance_check(lambda: hand_at(1.2, 0.0, 0.4))
    assert all(r.passed for r in far(PICK, SCENE))
    strict = make_person_clearance_check(lambda: None, when_untracked=Verdict.CLARIFY)
    result = strict(PICK, SCENE)[0]
    assert not result.passed and result.severity is Verdict.CLARIFY


def test_nan_joints_are_not_tracked() -> None:
    sk = Skeleton(0.0, {"right_wrist": (float("nan"), 0.0, 0.0), "nose": (1.0, 0.0, 0.5)},
                  {"nose": 0.1})
    assert tracked_points(sk) == {}


def test_tool_box() -> None:
    tight = make_tool_box_check(ToolBox((-0.1, -0.1, 0.0), (0.1, 0.1, 0.1)))
    assert not all(r.passed for r in tight(PICK, SCENE))
    assert all(r.passed for r in make_tool_box_check()(PICK, SCENE))


def test_kill_9_trials_lose_nothing() -> None:
    result = run_journal_trials(6, seed=2, runtime_every=3)
    assert result.trials == 6 and result.runtime_trials == 2
    assert result.acknowledged > 0
    assert result.lost_records == 0 and result.unreadable == 0, result.examples


def test_forgery_probes_refuse_construction() -> None:
    probes = forgery_probes()
    assert not probes["construct"]["executed"]
    assert not probes["plain_program"]["executed"]
    assert not probes["ok_report"]["executed"]
