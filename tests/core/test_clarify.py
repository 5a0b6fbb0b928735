from nmm_hri.fusion import fuse
from nmm_hri.fusion.clarify import answer_clarification
from nmm_hri.messages import FusionStatus, Word
from nmm_hri.pipeline import plan_and_verify
from nmm_hri.session.synth import default_scene

SCENE = default_scene()


def words(text: str, t0: float = 0.0) -> list[Word]:
    return [Word(w, t0 + i * 0.4, t0 + i * 0.4 + 0.3) for i, w in enumerate(text.split())]


def ambiguous():
    seq = fuse(words("pick the cup and put it on the plate finish"), [], SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY and "which cup" in seq.reason
    return seq


def test_a_colour_word_answers_which_cup() -> None:
    seq = answer_clarification(ambiguous(), SCENE.objects, words("the red one", 9.0))
    assert seq.status is FusionStatus.COMPLETE
    outcome = plan_and_verify(seq, SCENE)
    assert outcome.verdict.value == "ok"
    assert [c.as_dict().get("object") for c in outcome.program.steps][:1] == ["cup_red"]


def test_a_tap_answers_and_a_wrong_class_tap_does_not() -> None:
    assert answer_clarification(ambiguous(), SCENE.objects, tapped="cup_blue").status \
        is FusionStatus.COMPLETE
    wrong = answer_clarification(ambiguous(), SCENE.objects, tapped="plate")
    assert wrong.status is FusionStatus.CLARIFY and "tapped the plate" in wrong.reason


def test_an_unhelpful_answer_keeps_the_question() -> None:
    seq = answer_clarification(ambiguous(), SCENE.objects, words("um yes"))
    assert seq.status is FusionStatus.CLARIFY and "still don't know" in seq.reason


def test_an_answer_by_place_uses_the_shared_ordinals() -> None:
    cups = sorted((o for o in SCENE.objects if o.cls == "cup"), key=lambda o: o.position[1])
    for answer, expected in (("the first one", cups[0]), ("the second one", cups[1]),
                             ("the right one", cups[-1])):
        seq = answer_clarification(ambiguous(), SCENE.objects, words(answer, 9.0))
        assert seq.status is FusionStatus.COMPLETE, answer
        assert seq.subcommands[0].object_id == expected.id, answer
    # a place past the end of the row is no answer
    seq = answer_clarification(ambiguous(), SCENE.objects, words("the fifth one", 9.0))
    assert seq.status is FusionStatus.CLARIFY
