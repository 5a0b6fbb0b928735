"""Property-based tests: random streams into fusion, random programs into the verifier."""

import string

from hypothesis import given, settings
from hypothesis import strategies as st

from nmm_hri.fusion import fuse
from nmm_hri.messages import ActionProgram, PointingRay, SkillCall, Verdict, Word
from nmm_hri.pipeline import interpret
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier
from nmm_hri.vocabulary import default_vocabulary

SCENE = default_scene()
VOCAB = [*default_vocabulary().known_words(), "it", "into", "the", "ninety", "45", "a"]

finite = st.floats(-5, 5, allow_nan=False)
word_text = st.one_of(st.sampled_from(VOCAB), st.text(string.printable, max_size=12))


@st.composite
def word_streams(draw):
    texts = draw(st.lists(word_text, max_size=25))
    t = 0.0
    out = []
    for text in texts:
        t += draw(st.floats(0.0, 2.0))
        out.append(Word(text, t, t + draw(st.floats(0.0, 0.6))))
    return out


rays = st.lists(st.builds(
    PointingRay, t=st.floats(0, 30), origin=st.tuples(finite, finite, finite),
    direction=st.tuples(finite, finite, finite).filter(lambda d: sum(x * x for x in d) > 1e-3),
), max_size=60)


@settings(max_examples=300, deadline=None)
@given(word_streams(), rays)
def test_fusion_never_crashes_and_never_passes_a_bad_program(ws, rs) -> None:
    seq = fuse(ws, rs, SCENE.objects)
    assert seq.status.value in ("complete", "clarify", "cancelled", "rejected")
    outcome = interpret(ws, rs, SCENE)
    if outcome.verdict is Verdict.OK:
        assert outcome.verified is not None
        # whatever passed must re-verify on its own
        report, again = Verifier().verify(outcome.verified.program, SCENE)
        assert again is not None
    else:
        assert outcome.verified is None and outcome.reason


values = st.one_of(st.none(), st.booleans(), st.integers(-1000, 1000),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=10),
                   st.sampled_from([o.id for o in SCENE.objects]))
skill_names = st.one_of(st.sampled_from(
    ["home", "pick", "place", "put_down", "pour", "push", "wipe", "throw", "hand_over"]),
    st.text(max_size=8))
arg_names = st.sampled_from(["object", "target", "angle_deg", "hold_s", "speed", "direction",
                             "near", "distance_m", "area", "passes", "bin", "x"])
calls = st.builds(SkillCall, skill_names, st.lists(st.tuples(arg_names, values), max_size=5)
                  .map(tuple))


@settings(max_examples=400, deadline=None)
@given(st.lists(calls, max_size=12))
def test_verifier_never_crashes_and_only_well_formed_programs_pass(steps) -> None:
    report, verified = Verifier().verify(ActionProgram(tuple(steps)), SCENE)
    if verified is None:
        assert report.verdict is not Verdict.OK and report.reason
        return
    from nmm_hri.api import SKILLS

    holding = None
    for call in steps:
        spec = SKILLS[call.skill]
        assert len({k for k, _ in call.args}) == len(call.args)
        for key, value in call.args:
            arg = spec.arg(key)
            assert arg is not None
            if arg.kind == "object":
                assert SCENE.get(value) is not None
            if arg.kind in ("float", "int"):
                assert arg.minimum is None or value >= arg.minimum
                assert arg.maximum is None or value <= arg.maximum
        if spec.needs_held is True:
            assert holding is not None
        if spec.needs_held is False:
            assert holding is None
        if call.skill == "pick":
            holding = call.arg("object")
        elif call.skill in ("place", "throw", "hand_over", "put_down"):
            holding = None
