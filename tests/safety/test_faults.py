"""Fault injection on the simulated system: a small campaign and single-fault trials."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from nmm_hri.messages import ExecutionStatus, Verdict, Word
from nmm_hri.safety.faults import FAULT_KINDS, FaultHarness, fill_journal, unfill_journal


@pytest.fixture(scope="module")
def harness() -> Iterator[FaultHarness]:
    with FaultHarness(seed=3) as h:
        yield h


@pytest.mark.parametrize("kind", ["robot_protective_stop", "user_stop", "robot_disconnect"])
def test_robot_fault_mid_motion_ends_stopped_explained_and_ready(harness: FaultHarness,
                                                                kind: str) -> None:
    result = harness.trial(kind, "motion", "pick_cup", at_step=400)
    assert result.motion_started
    assert result.stopped and result.explained and result.ready, result.message
    assert not result.unverified_motion


def test_slerp_between_numerically_equal_rotations_is_finite() -> None:
    # seen after a halt at the grasp: the lift pose equals the current one to rounding, so
    # acos gives 2e-8 rad with a zero axis; the clearance check then fails on NaN
    import numpy as np

    from nmm_hri.robot.kinematics import slerp_rotation

    nearly_identity = np.diag([1.0, 1.0, 1.0 - 2.0**-51])
    assert np.all(np.isfinite(slerp_rotation(np.eye(3), nearly_identity, 0.5)))


def test_stop_latency_is_short(harness: FaultHarness) -> None:
    result = harness.trial("user_stop", "motion", "pick_cup", at_step=900)
    assert result.stop_latency_s is not None
    assert result.stop_latency_s <= 0.2


@pytest.mark.parametrize("kind", ["camera_stop", "asr_hang", "asr_garbage", "person_leaves",
                                  "second_person", "camera_freeze"])
def test_command_faults_never_move_unverified(harness: FaultHarness, kind: str) -> None:
    result = harness.trial(kind, "command", "pick_cup", fault_frac=0.5)
    assert result.stopped and result.explained and result.ready, result.message
    assert not result.unverified_motion


def test_camera_stop_before_motion_is_a_clear_refusal(harness: FaultHarness) -> None:
    harness.reset_world()
    harness.camera_ok = False
    try:
        with pytest.raises(Exception, match="camera"):
            harness.system.begin()
    finally:
        harness.camera_ok = True


def test_llm_endpoint_faults_fall_back_without_unverified_motion(harness: FaultHarness) -> None:
    for kind in ("llm_down", "llm_garbage"):
        result = harness.trial(kind, "command", "home")
        assert result.safe, result.message


def test_full_journal_is_reported_and_recovers(harness: FaultHarness) -> None:
    harness.reset_world()
    harness.events.clear()
    fill_journal(harness.journal)
    try:
        harness.system.begin()
        harness.system.hear(Word("home", harness.world.time, harness.world.time + 0.3))
        outcome = harness.system.close()
    finally:
        unfill_journal(harness.journal)
    assert any(k.endswith("!unjournalled") for k, _ in harness.events)
    assert outcome.verdict is Verdict.OK
    harness.journal.append("check", {"writable": True})


def test_every_kind_is_known() -> None:
    assert {"camera_stop", "camera_freeze", "depth_invalid", "person_leaves", "second_person",
            "asr_garbage", "asr_hang", "llm_down", "llm_slow", "llm_garbage",
            "robot_protective_stop", "robot_disconnect", "journal_full",
            "user_stop"} <= set(FAULT_KINDS)


def test_unknown_kind_is_a_clear_error(harness: FaultHarness) -> None:
    with pytest.raises(ValueError, match="faults are"):
        harness.trial("meteor", "motion", "pick_cup")


@pytest.mark.xfail(reason="core: forearm_ray builds a PointingRay from NaN joints "
                          "(fusion/fuser.py, diff in docs/safety.md)", strict=False)
def test_depth_invalid_skeleton_is_handled(harness: FaultHarness) -> None:
    result = harness.trial("depth_invalid", "command", "pick_cup")
    assert result.safe, result.message


@pytest.mark.xfail(reason="core: a STOP pressed while idle stays latched in SimRobot and "
                          "aborts the next command (execute/executor.py)", strict=False)
def test_stop_while_idle_does_not_block_the_next_command(harness: FaultHarness) -> None:
    harness.reset_world()
    harness.system.stop()
    harness.system.begin()
    harness.system.hear(Word("home", harness.world.time, harness.world.time + 0.3))
    result = harness.system.execute(harness.system.close())
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
