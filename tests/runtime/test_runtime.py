"""The runtime end to end in the simulated scene: heard + seen -> verified -> physical."""

import threading

import pytest

pytest.importorskip("mujoco")

from nmm_hri.demo import ScriptedSpeaker, perform  # noqa: E402
from nmm_hri.journal import Journal  # noqa: E402
from nmm_hri.messages import ExecutionStatus, Verdict, Word  # noqa: E402
from nmm_hri.runtime import InteractionSystem  # noqa: E402
from nmm_hri.session.examples import PAPER_SCENARIOS  # noqa: E402
from nmm_hri.sim.world import SimWorld  # noqa: E402

SCENARIOS = {s.name: s for s in PAPER_SCENARIOS}


@pytest.fixture
def system(tmp_path):
    world = SimWorld("default", seed=0)
    with Journal(tmp_path / "journal.db") as journal:
        yield InteractionSystem(world, journal=journal)
    world.close()


def test_pointing_and_speech_pick_the_cup_physically(system) -> None:
    outcome, _ = perform(system, SCENARIOS["pick_cup"], ScriptedSpeaker())
    assert outcome.verdict is Verdict.OK, outcome.reason
    assert outcome.sequence.subcommands[0].object_id == "cup_red"
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
    assert system.world.held_object() == "cup_red"
    kinds = [r.kind for r in system.journal.records()]
    assert kinds.index("outcome") < kinds.index("execute") < kinds.index("result")


def test_an_unverified_outcome_never_moves(system) -> None:
    system.begin()
    for i, text in enumerate(["pour", "it", "into", "that", "bowl", "finish"]):
        system.hear(Word(text, i * 0.4, i * 0.4 + 0.3))
    outcome = system.close()
    assert outcome.verdict is not Verdict.OK
    q_before = system.world.data.qpos[:6].copy()
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.FAILED and "not executed" in result.message
    assert (system.world.data.qpos[:6] == q_before).all()


def test_a_question_is_answered_and_then_runs(system) -> None:
    system.begin()
    for i, text in enumerate(["pick", "the", "cup", "finish"]):
        system.hear(Word(text, i * 0.4, i * 0.4 + 0.3))
    outcome = system.close()
    assert outcome.verdict is Verdict.CLARIFY and "which cup" in outcome.reason
    answered = system.answer([Word("blue", 3.0, 3.3)])
    assert answered is not None and answered.verdict is Verdict.OK
    assert answered.sequence.subcommands[0].object_id == "cup_blue"


def test_stop_mid_motion_halts_and_the_system_takes_the_next_command(system) -> None:
    outcome, _ = perform(system, SCENARIOS["pick_cup"], ScriptedSpeaker())
    world = system.world
    t_go = world.time

    def stop_soon(w: SimWorld) -> None:
        if w.time > t_go + 0.8:
            system.stop()

    world.add_frame_hook(stop_soon, 0.02)
    result = system.execute(outcome)
    world.clear_frame_hooks()
    assert result.status is ExecutionStatus.STOPPED
    world.advance(0.2)
    assert abs(world.data.qvel[:6]).max() < 0.05  # the arm is still
    # ready for the next command without a restart
    system.begin()
    system.hear(Word("home", world.time, world.time + 0.3))
    home = system.close()
    assert home.verdict is Verdict.OK
    assert system.execute(home).status is ExecutionStatus.SUCCEEDED
    assert threading.active_count() >= 1


def _hand_at(p: tuple[float, float, float]):
    from nmm_hri.messages import Skeleton

    return Skeleton(0.0, {"right_wrist": p, "right_index": p}, {"right_wrist": 0.9,
                                                                 "right_index": 0.9})


def _pick_red(system):
    system.begin()
    for i, text in enumerate(["pick", "the", "red", "cup", "finish"]):
        system.hear(Word(text, i * 0.4, i * 0.4 + 0.3))
    return system.close()


def test_the_arm_slows_near_a_hand_and_keeps_clear_of_the_person(system) -> None:
    cup = system.scene().get("cup_red")
    assert cup is not None
    x, y, _ = cup.position
    far = _pick_red(system)
    assert far.verdict is Verdict.OK and far.program is not None
    assert far.program.steps[0].arg("speed") == 0.15  # the person sits well away
    system._skeleton = _hand_at((x + 0.18, y, 0.20))  # a hand 18 cm from the cup, in the air
    near = _pick_red(system)
    assert near.verdict is Verdict.OK, near.reason
    assert near.program is not None and near.program.steps[0].arg("speed") == 0.08
    system._skeleton = _hand_at((x, y, cup.top_z + 0.05))  # a hand right over the cup
    over = _pick_red(system)
    assert over.verdict is Verdict.REJECTED and "from your right" in over.reason
    q_before = system.world.data.qpos[:6].copy()
    assert system.execute(over).status is ExecutionStatus.FAILED
    assert (system.world.data.qpos[:6] == q_before).all()


def test_a_hand_reaching_in_during_a_motion_stops_the_arm(tmp_path) -> None:
    """The person is watched while the arm moves: a hand that comes over the cup while the
    arm goes to pick it stops the arm there, and the result says why."""
    from nmm_hri.robot.kinematics import fk_tool

    world = SimWorld("default", seed=0)
    cup = world.scene_state().get("cup_red")
    assert cup is not None
    start = [0.0]
    hand = (cup.position[0], cup.position[1], cup.top_z + 0.08)

    def person():
        # the hand reaches over the cup 1.5 s into the motion
        return _hand_at(hand) if world.time > start[0] + 1.5 else None

    system = InteractionSystem(world, skeleton_source=person)
    outcome = _pick_red(system)
    assert outcome.verdict is Verdict.OK, outcome.reason
    start[0] = world.time
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.STOPPED
    assert "your right" in result.message and "came within" in result.message
    tool = fk_tool(world.data.qpos[:6])[:3, 3]
    assert abs(tool[0] - hand[0]) + abs(tool[1] - hand[1]) < 0.25  # stopped on the way
    world.advance(0.2)
    assert abs(world.data.qvel[:6]).max() < 0.05  # and holds still
    world.close()


def _shift(world: SimWorld, object_id: str, dx: float, dy: float) -> None:
    """Move an object on the table (as a person would), after the program was verified."""
    import mujoco

    m = world.model
    adr = int(m.jnt_qposadr[m.body_jntadr[world.object_body[object_id]]])
    world.data.qpos[adr] += dx
    world.data.qpos[adr + 1] += dy
    mujoco.mj_forward(m, world.data)


def test_the_executor_runs_the_plans_that_were_verified(system) -> None:
    system.begin()
    for i, text in enumerate("pick the red cup and put it on the plate finish".split()):
        system.hear(Word(text, i * 0.4, i * 0.4 + 0.3))
    made = system.plans.plans_made
    outcome = system.close()
    assert outcome.verdict is Verdict.OK, outcome.reason
    assert system.plans.plans_made == made + 1  # the cap and every check share one plan
    assert outcome.verified is not None
    verified_plans = outcome.verified.plan
    assert verified_plans is not None and verified_plans.plans is not None
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
    assert system.executor.replans == []
    assert system.plans.plans_made == made + 1  # nothing was planned again
    assert all(a is b for a, b in zip(system.executor.plans[-2:], verified_plans.plans,
                                      strict=True))
    assert system.executor.first_motion_t is not None


def test_an_object_moved_after_verification_is_planned_and_verified_again(system) -> None:
    outcome = _pick_red(system)
    assert outcome.verdict is Verdict.OK and outcome.verified is not None
    made = system.plans.plans_made
    _shift(system.world, "cup_red", 0.0, 0.03)
    system.world.settle(0.1)
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
    assert len(system.executor.replans) == 1 and "cup_red moved" in system.executor.replans[0]
    assert system.plans.plans_made == made + 1  # planned again, from where the cup is now
    assert system.world.held_object() == "cup_red"


def test_a_plan_that_no_longer_verifies_never_moves(system) -> None:
    outcome = _pick_red(system)
    assert outcome.verdict is Verdict.OK
    _shift(system.world, "cup_red", 0.5, 0.0)  # out of the arm's reach
    system.world.settle(0.1)
    q_before = system.world.data.qpos[:6].copy()
    result = system.execute(outcome)
    assert result.status is ExecutionStatus.FAILED
    assert "does not verify again" in result.message and "cup_red moved" in result.message
    assert system.executor.first_motion_t is None
    assert abs(system.world.data.qpos[:6] - q_before).max() < 1e-3


def test_speech_text_says_it_was_chosen_not_that_asr_is_missing() -> None:
    from nmm_hri.demo import best_speaker

    assert "no ASR installed" not in best_speaker("text").name
    assert "--speech text" in best_speaker("text").name
