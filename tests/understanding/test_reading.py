"""The understanding stage: the words read as structure, and fusion acting on that reading."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from nmm_hri.errors import ActionDefinitionError
from nmm_hri.fusion import CommandFuser, fuse
from nmm_hri.messages import FusionStatus, PointingRay, Verdict, Word
from nmm_hri.session.synth import default_scene
from nmm_hri.understanding import understand
from nmm_hri.understanding.lexicon import parse_lexicon

SCENE = default_scene()


def words(text: str, t0: float = 0.0, step: float = 0.4) -> list[Word]:
    return [Word(w, t0 + i * step, t0 + i * step + 0.3) for i, w in enumerate(text.split())]


def rays_at(target: str, t0: float, t1: float, origin=(1.0, -0.2, 0.4)) -> list[PointingRay]:
    obj = SCENE.get(target)
    assert obj is not None
    d = np.asarray(obj.position) - np.asarray(origin)
    return [PointingRay(t, origin, tuple(d)) for t in np.arange(t0, t1, 1 / 30)]


def rays_at_point(xyz: tuple[float, float, float], t0: float, t1: float,
                  origin=(1.0, -0.2, 0.4)) -> list[PointingRay]:
    d = np.asarray(xyz) - np.asarray(origin)
    return [PointingRay(t, origin, tuple(d)) for t in np.arange(t0, t1, 1 / 30)]


def steps(text: str, rays: list[PointingRay] = ()) -> tuple[str, list[tuple]]:
    seq = fuse(words(text), rays, SCENE.objects)
    return seq.status.value, [(s.action, s.object_id, dict(s.metrics)) for s in seq.subcommands]


def kinds(text: str) -> list[str]:
    return [f"{t.kind}:{t.value}" for t in understand(words(text), SCENE.objects).tokens]


# ------------------------------------------------------------------ the reading itself
def test_a_correction_replaces_the_object_it_matches() -> None:
    assert kinds("pick up the red cup, sorry, the blue one") == [
        "action:pick", "colour:blue", "class:cup"]
    # the repair names a cup: the cup is corrected, not the bowl said last
    assert kinds("put the blue cup in the green bowl, sorry, I mean the red cup") == [
        "action:put", "colour:red", "class:cup", "prep:in", "colour:green", "class:bowl"]


def test_restarts_collapse_and_false_starts_drop() -> None:
    assert kinds("pick, pick this, this cup up") == ["action:pick", "pronoun:this", "class:cup"]
    assert kinds("th- throw the, the rubbish away")[:2] == ["action:throw", "class:rubbish"]


def test_cancel_anywhere_and_a_new_command_after_it() -> None:
    assert understand(words("pour this into oh never mind"), SCENE.objects).cancelled
    reading = understand(words("pick the red cup, forget it, pick the blue cup"), SCENE.objects)
    assert not reading.cancelled
    assert [f"{t.kind}:{t.value}" for t in reading.tokens] == [
        "action:pick", "colour:blue", "class:cup"]
    assert understand(words("wipe the table, actually, don't"), SCENE.objects).cancelled


def test_polite_not_is_not_a_cancel() -> None:
    reading = understand(words("could you pass me the red cup, if it's not too much trouble"),
                         SCENE.objects)
    assert not reading.cancelled and not reading.unknown


def test_unknown_words_and_dangers_are_reported() -> None:
    assert understand(words("pick this banana"), SCENE.objects).unknown == ("banana",)
    assert understand(words("throw the red cup at me"), SCENE.objects).danger == "at me"
    assert understand(words("stop stop"), SCENE.objects).stopped


def test_a_sound_alike_is_repaired_only_when_it_fits_the_scene() -> None:
    assert kinds("pick the read cup") == ["action:pick", "colour:red", "class:cup"]
    no_red = [o for o in SCENE.objects if o.colour != "red"]
    assert understand(words("pick the read cup"), no_red).unknown == ("read",)
    # an action sound-alike only where no action was heard
    assert kinds("poor it into the green bowl")[0] == "action:pour"


def test_the_data_file_is_checked() -> None:
    with pytest.raises(ActionDefinitionError, match="not a token"):
        parse_lexicon(tomllib.loads('[phrases]\n"gimme" = "verb:pass"\n'))


# ------------------------------------------------------------------ fusion on the reading
def test_issue_examples_no_longer_misread() -> None:
    assert steps("pick up the red cup , sorry , the blue one") == (
        "complete", [("pick", "cup_blue", {})])
    assert steps("push the plate away from me")[1] == [("push", "plate", {"direction": "away"})]
    assert steps("move the plate closer to me")[1] == [
        ("push", "plate", {"direction": "toward_user"})]
    assert steps("empty it into the yellow bowl")[1] == [("pour", "bowl_yellow", {})]
    assert steps("throw the red cup at me")[0] == "rejected"
    assert steps("pour this into oh never mind")[0] == "cancelled"
    status, subs = steps("pick this banana", rays_at("cup_red", 0, 2))
    assert status == "clarify" and subs[0][1] == "cup_red"
    assert steps("would you be so kind as to give me the red cup")[1] == [
        ("pick", "cup_red", {}), ("pass", None, {})]


def test_quantities_depend_on_the_action() -> None:
    assert steps("pour it into the green bowl halfway")[1] == [
        ("pour", "bowl_green", {"angle_deg": 45.0})]
    assert steps("pour just a little into the green bowl")[1][0][2] == {"angle_deg": 30.0}
    assert steps("push the plate a little to the left")[1] == [
        ("push", "plate", {"direction": "left", "distance_m": 0.05})]


def test_coordination_repeats_the_action() -> None:
    status, subs = steps("put the red cup in the green bowl and the blue cup in the yellow one")
    assert status == "complete"
    assert [(a, o) for a, o, _ in subs] == [("pick", "cup_red"), ("put", "bowl_green"),
                                          ("pick", "cup_blue"), ("put", "bowl_yellow")]


def test_relations_superlatives_and_order_on_the_scene() -> None:
    # default scene: the blue cup is the cup nearest the bottle
    bottle, cups = SCENE.get("bottle"), [o for o in SCENE.objects if o.cls == "cup"]
    assert bottle is not None
    nearest = min(cups, key=lambda o: np.hypot(o.position[0] - bottle.position[0],
                                               o.position[1] - bottle.position[1]))
    assert steps("the cup by the bottle , pick it up")[1] == [("pick", nearest.id, {})]
    left = min(cups, key=lambda o: o.position[1])
    assert steps("pick up the cup on the left")[1] == [("pick", left.id, {})]


def test_pointing_without_a_pronoun_selects_and_disagreement_asks() -> None:
    assert steps("pick up a cup", rays_at("cup_blue", 0, 2))[1] == [("pick", "cup_blue", {})]
    status, _ = steps("pick up the red cup", rays_at("cup_blue", 0, 2))
    assert status == "clarify"


def test_streaming_keeps_the_correction() -> None:
    from nmm_hri.fusion import CommandFuser

    fuser = CommandFuser(SCENE.objects)
    for w in words("put it in the green bowl , no wait , the yellow bowl"):
        fuser.add_word(w)
    seq = fuser.finish()
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("put", "bowl_yellow")]
    assert seq.status is FusionStatus.COMPLETE


def test_the_bin_is_where_a_throw_goes() -> None:
    assert steps("put the rubbish in the bin")[1] == [("pick", "rubbish", {}), ("throw", None, {})]
    assert steps("toss the rubbish in the trash")[1] == [("pick", "rubbish", {}),
                                                         ("throw", None, {})]


def test_describing_words_before_a_noun_are_harmless_but_unknown_nouns_are_not() -> None:
    assert steps("pick up the lovely red cup")[1] == [("pick", "cup_red", {})]
    assert understand(words("pick up the awfully red cup"), SCENE.objects).unknown == ()
    # "between" is read now; what lies between the two bowls is rubbish, no container:
    # nothing is poured (the verifier refuses a pour into it)
    from nmm_hri.messages import Verdict
    from nmm_hri.pipeline import interpret
    held = dataclasses.replace(SCENE, holding="cup_red")
    assert interpret(words("pour it between the bowls"), [], held).verdict is not Verdict.OK
    status, _ = steps("pick up the turquoise cup")
    assert status == "clarify"  # a colour no cup has, not any cup


def test_asides_reasons_and_verbless_commands() -> None:
    # a reason in its own clause carries nothing; a subordinate clause is not a step
    assert steps("pour it into the green bowl , I'm driving later")[1] == [
        ("pour", "bowl_green", {})]
    assert steps("wipe the plate before I put my toast on it")[1] == [("clean", "plate", {})]
    # no verb: an object and a target is a put, "to me" a hand-over
    assert steps("the red cup in the green bowl please")[1] == [
        ("pick", "cup_red", {}), ("put", "bowl_green", {})]
    assert steps("red cup to me")[1] == [("pick", "cup_red", {}), ("pass", None, {})]
    # "don't lift it" leaves the lift out
    assert steps("slide the plate to my left , don't lift it")[1] == [
        ("push", "plate", {"direction": "left"})]
    # a count is not an angle
    _, subs = steps("pour it into the smaller of the two bowls")
    assert subs and all("angle_deg" not in m for _, _, m in subs)


def test_it_refers_back_even_while_the_arm_still_points() -> None:
    # the arm drifts onto the red cup while "it" is said: "it" is still the rubbish
    rays = rays_at("rubbish", 0.0, 1.2) + rays_at("cup_red", 1.2, 3.0)
    assert steps("pick this rubbish and throw it finish", rays)[1] == [
        ("pick", "rubbish", {}), ("throw", None, {})]


# ------------------------------------------------------------------ nothing said is dropped
@pytest.mark.parametrize("text,heard", [
    # two targets for one put: the step takes the last, the other is asked about, never
    # dropped silently
    ("take the red cup to the green bowl the yellow bowl finish", "the green bowl"),
    ("put the red cup on the plate, a little finish", "'a little'"),
    ("pick the red cup, the blue cup finish", "the blue cup"),
])
def test_a_said_object_or_amount_that_no_step_uses_is_asked_about(text: str, heard: str) -> None:
    seq = fuse(words(text), (), SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY
    assert f"I heard {heard} but not what to do with it" in seq.reason


@pytest.mark.parametrize("text,expect", [
    ("the cup, the red cup, give it to me finish", [("pick", "cup_red"), ("pass", None)]),
    ("clean the table with the towel finish", [("clean", None)]),
    ("throw the rubbish in the bin finish", [("pick", "rubbish"), ("throw", None)]),
    ("push the plate away from me a little finish", [("push", "plate")]),
])
def test_a_restated_object_a_tool_or_the_bin_of_a_throw_is_no_leftover(
        text: str, expect: list[tuple[str, str | None]]) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


@pytest.mark.parametrize("text,expect", [
    # a negated object with nothing said instead is taken back: the step has no object
    ("pick up the blue cup - no, not that one finish", "clarify"),
    # ... unless it names another thing
    ("pick the blue cup, not the other one finish", [("pick", "cup_blue")]),
    ("put the red cup on the plate and the blue one... no, forget the blue one finish",
     [("pick", "cup_red"), ("put", "plate")]),
    ("put the red cup on the plate, actually no, in the green bowl finish",
     [("pick", "cup_red"), ("put", "bowl_green")]),
    ("push the plate away... sorry, I mean toward the bottle finish", [("push", "plate")]),
    # one step per target, and a leading step without its verb before "after that"
    ("take the bottle, pour a little into the red cup, a little into the blue cup finish",
     [("pick", "bottle"), ("pour", "cup_red"), ("pour", "cup_blue")]),
    ("first the rubbish in the bin, after that wipe the table finish",
     [("pick", "rubbish"), ("throw", None), ("clean", None)]),
])
def test_corrections_take_backs_and_steps(text: str, expect) -> None:
    status, got = steps(text)
    if expect == "clarify":
        assert status == "clarify", got
        return
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect
    if "toward the bottle" in text:
        assert got[0][2].get("near") == "bottle" and "direction" not in got[0][2]


def test_a_cancel_waits_for_what_may_follow_it() -> None:
    fuser = CommandFuser(SCENE.objects)
    for w in words("pour the bottle into the green bowl, no, cancel that -"):
        fuser.add_word(w)
    assert fuser.pause_needed() == fuser.config.pause_s  # not the short pause


@pytest.mark.parametrize("text,expect", [
    ("grab the red cup for me finish", [("pick", "cup_red"), ("pass", None)]),
    ("lift the red cup for me finish", [("pick", "cup_red")]),  # the lift is the request
    ("nab me the blue cup, would ya finish", [("pick", "cup_blue"), ("pass", None)]),
    ("bung it on the plate finish", [("put", "plate")]),
])
def test_informal_asking_from_the_data_file(text: str, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got][-len(expect):] == expect


def test_left_and_right_before_a_noun_say_which_one() -> None:
    assert kinds("put the left cup on the plate") == [
        "action:put", "ordinal:leftmost", "class:cup", "prep:on", "class:plate"]
    assert kinds("push the cup left") == ["action:push", "class:cup", "control:left"]


@pytest.mark.parametrize("text,expect", [
    ("move the plate, push it, away from me a bit finish", [("push", "plate")]),
    ("put the red cup on the plate - no, on the - hmm, I don't know finish", "clarify"),
    ("um, the cup - no - the red cup, on the plate finish",
     [("pick", "cup_red"), ("put", "plate")]),
    ("the plate, stick the red cup on it finish",
     [("pick", "cup_red"), ("put", "plate")]),
    ("nudge the plate a little toward me, and the green bowl too finish",
     [("push", "plate"), ("push", "bowl_green")]),
    ("sling the rubbish over to me finish", [("pick", "rubbish"), ("pass", None)]),
    ("throw the box away its empty finish", "clarify"),  # no box here; never an 'empty'
])
def test_restarts_places_said_first_and_repeated_steps(text: str, expect) -> None:
    status, got = steps(text)
    if expect == "clarify":
        assert status == "clarify", got
        assert all(a != "flush" for a, _, _ in got)
        return
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect
    if "nudge" in text:  # the repeated step goes the same way, as far
        assert got[0][2] == got[1][2] and got[1][2]["direction"] == "toward_user"


def test_do_the_same_with_repeats_the_steps_with_the_new_object() -> None:
    status, got = steps("empty the red cup, put it back, and do the same with the blue one finish")
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == [
        ("pick", "cup_red"), ("flush", None), ("put_down", None),
        ("pick", "cup_blue"), ("flush", None)]  # the same main step; it is not put back
    # nothing to do the same with: asked, never the first part alone
    status, got = steps("empty the red cup and do the same with finish")
    assert status == "clarify"


def test_a_list_of_objects_each_with_its_place_is_one_step_each() -> None:
    status, got = steps("the red cup on the plate, the blue cup in the green bowl finish")
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == [
        ("pick", "cup_red"), ("put", "plate"), ("pick", "cup_blue"), ("put", "bowl_green")]


def test_polite_words_inside_a_phrase_and_a_finished_thing() -> None:
    assert kinds("could I possibly have the red cup")[:1] == ["action:pass"]
    # "finished" describes the box; it does not end the command
    status, got = steps("the rubbish is finished, bin it finish")
    assert status == "complete" and [(a, o) for a, o, _ in got] == [
        ("pick", "rubbish"), ("throw", None)]


def test_the_contents_of_a_bottle_are_poured() -> None:
    # no verb, the bottle named: its milk goes in; holding it, "into the bowl" is a pour too
    status, got = steps("the bottle in the green bowl finish")
    assert status == "complete" and [(a, o) for a, o, _ in got] == [
        ("pick", "bottle"), ("pour", "bowl_green")]
    seq = fuse(words("into the yellow bowl finish"), (), SCENE.objects, holding="bottle")
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("pour", "bowl_yellow")]
    # a cup is put, not poured
    status, got = steps("the red cup in the green bowl finish")
    assert [(a, o) for a, o, _ in got] == [("pick", "cup_red"), ("put", "bowl_green")]


@pytest.mark.parametrize("text,expect", [
    ("empty the red cup in the bin but keep hold of it finish", [("pick", "cup_red"),
                                                                ("flush", None)]),
    ("lift the red cup and set it down in the green bowl finish",
     [("pick", "cup_red"), ("put", "bowl_green")]),
    ("fill the green bowl halfway with the milk finish", [("pick", "bottle"),
                                                          ("pour", "bowl_green")]),
    ("four the red cup into the green bowl finish", [("pick", "cup_red"), ("pour", "bowl_green")]),
    ("give me the red cup, the blue one, sorry", [("pick", "cup_blue"), ("pass", None)]),
    ("take the red cup - sorry, not the red, the blue - and give it to me finish",
     [("pick", "cup_blue"), ("pass", None)]),
    ("throw the towel away, no no, don't, just wipe the plate with it finish",
     [("clean", "plate")]),
    ("wipe the table, then the red cup goes on the plate finish",
     [("clean", None), ("pick", "cup_red"), ("put", "plate")]),
    ("right, um... put the blue cup in the...", "clarify"),
    ("wipe the blue one", "clarify"),  # the towel or the cup: never the table instead
])
def test_more_ways_people_say_it(text: str, expect) -> None:
    status, got = steps(text)
    if expect == "clarify":
        assert status == "clarify", got
        return
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


def test_a_misheard_word_becomes_the_command_word_it_sounds_like_where_one_goes() -> None:
    assert kinds("pig up the read cup") == ["action:pick", "colour:red", "class:cup"]
    assert kinds("pour it into the grin bowl") == [
        "action:pour", "it:it", "prep:into", "colour:green", "class:bowl"]
    # a marker or a word where no command word goes is never repaired
    assert "colour:white" not in kinds("hand me the cup, wait, not the cup, the bowl")
    assert kinds("pause, pause") == []
    assert "class:plate" not in kinds("move to the door")  # sounds like "tray", starts unlike it


@pytest.mark.parametrize("text,expect", [
    ("pour the bottle in the green bowl, and then pour the red cup in too finish",
     [("pick", "bottle"), ("pour", "bowl_green"), ("pick", "cup_red"), ("pour", "bowl_green")]),
    ("clean the plate, no, don't do that. push it towards me finish", [("push", "plate")]),
    ("never mind the cups, just chuck the rubbish away finish", [("pick", "rubbish"),
                                                                ("throw", None)]),
    ("it would be lovely if you could wipe the table when you get a moment finish",
     [("clean", None)]),
    ("pour it into the green bowl, tilt it about seventy degrees finish",
     [("pour", "bowl_green")]),
])
def test_places_and_objects_carried_over(text: str, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect
    if "seventy" in text:
        assert got[0][2]["angle_deg"] == 70


def test_doing_it_oneself_is_a_cancel() -> None:
    assert steps("give me the red cup. oh, don't bother, I'll get it myself")[0] == "cancelled"


@pytest.mark.parametrize("text,expect", [
    ("gie's the wee bowl, pet finish", None),  # (no small bowl here: only the reading)
    ("pit the red cup intae the green bowl, would ye finish",
     [("pick", "cup_red"), ("put", "bowl_green")]),
    ("push the red cup to the left side, little bit finish", [("push", "cup_red")]),
    ("put the red cup on the plate. then back home finish",
     [("pick", "cup_red"), ("put", "plate"), ("home", None)]),
    ("give me the red cup... no, I don't want it anymore", "cancelled"),
    ("pour the bottle in the green bowl, put the bottle back, then the red cup, just a bit "
     "finish", [("pick", "bottle"), ("pour", "bowl_green"), ("put_down", None),
                ("pick", "cup_red"), ("pour", "bowl_green")]),
])
def test_dialect_fragments_and_what_a_step_repeats(text: str, expect) -> None:
    status, got = steps(text)
    if expect is None:
        assert kinds(text)[:2] == ["action:pass", "superlative:smallest"]
        return
    if expect == "cancelled":
        assert status == "cancelled", got
        return
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect
    if "left side" in text:
        assert got[0][2] == {"direction": "left", "distance_m": 0.05}
    if "just a bit" in text:
        assert got[-1][2].get("angle_deg") == 30


@pytest.mark.parametrize("text,expect", [
    ("Rubbish. Bin.", [("pick", "rubbish"), ("throw", None)]),
    ("Red cup. Plate.", [("pick", "cup_red"), ("put", "plate")]),
    ("Cup. Red one. Here.", [("pick", "cup_red"), ("pass", None)]),
    ("Right. Red cup on the plate. Go.", [("pick", "cup_red"), ("put", "plate")]),
    ("pick up the rubbish, bin it finish", [("pick", "rubbish"), ("throw", None)]),
    ("the green bowl, not the yellow one, put the red cup in the green bowl finish",
     [("pick", "cup_red"), ("put", "bowl_green")]),
    ("the rubbish there, would you throw it away finish", [("pick", "rubbish"),
                                                          ("throw", None)]),
])
def test_terse_fragments_and_things_said_first(text: str, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


def test_a_measure_the_step_cannot_use_is_asked_about() -> None:
    status, got = steps("the rubbish, about 16 cm from the plate. Bin it.")
    assert status == "clarify"


def test_a_noun_said_after_pointing_at_another_thing_is_no_disagreement() -> None:
    # the arm still on the red cup as "plate" starts: the plate is the only plate
    ws = words("put the red cup on the plate finish")
    rays = rays_at("cup_red", 0.2, 2.3)  # from "the" to just after "on"
    seq = fuse(ws, rays, SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "cup_red"), ("put", "plate")]


@pytest.mark.parametrize("text,expect", [
    ("Bottle. Back a bit.", [("push", "bottle")]),
    ("pass me the red cup, then the blue cup, then home finish",
     [("pick", "cup_red"), ("pass", None), ("pick", "cup_blue"), ("pass", None),
      ("home", None)]),
])
def test_a_direction_alone_is_a_push_and_a_hand_over_is_no_wish_after_then(text, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


@pytest.mark.parametrize("text,expect", [
    ("fetch this cup and leave it on that plate", [("pick", "cup_red"), ("put", "plate")]),
    ("hold this cup for me", [("pick", "cup_red")]),  # holding is the request
])
def test_a_fetch_for_a_put_is_a_pick(text: str, expect) -> None:
    ws = words(text)
    rays = rays_at("cup_red", 0.2, 1.6) + rays_at("plate", 2.4, 3.6)
    seq = fuse(ws, rays, SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == expect


@pytest.mark.parametrize("text,expect", [
    # a word broken off is no word: "gr-", "b-", "yel-"
    ("pick up the the gr- the green, the green bottle", [("pick", "bottle")]),
    ("put it on the b- on the bowl, no, on the plate", [("put", "plate")]),
    # "t'" is Yorkshire for "the"
    ("Give t'table a wipe, it's mucky", [("clean", None)]),
    # the wipe fetches its towel: a pick of it before the wipe is no step
    ("take the blue towel and wipe the red cup.", [("clean", "cup_red")]),
    ("nab the rag and give the plate a once-over", [("clean", "plate")]),
    # "a small bit" is a little, never the rubbish ("bit")
    ("push the bottle over towards me a small bit", [("push", "bottle")]),
    # what it is, not which one: "was a wedding present", "they're a pair"
    ("hand me the green bowl, it was a wedding present", [("pick", "bowl_green"), ("pass", None)]),
    # terse: the thing, then where it goes ("Grey one. Bin.")
    ("Grey one. Bin.", [("pick", "rubbish"), ("throw", None)]),
    # a colour-only correction after "in the bin" corrects the thing, the bin has no colour
    ("yeet the red cup in the bin, nah wait, my bad, the blue one",
     [("pick", "cup_blue"), ("throw", None)]),
])
def test_broken_words_dialect_tools_and_descriptions(text: str, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


def test_a_target_named_by_colour_is_the_one_that_can_take_it() -> None:
    # a blue cup and a blue towel: only the cup can be poured into; the held cup is no target
    seq = fuse(words("pour it into the blue one"), [], SCENE.objects, holding="cup_red")
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("pour", "cup_blue")]
    # a pick names no target: two blue things stay a question
    assert fuse(words("pick up the blue one"), [], SCENE.objects).status is FusionStatus.CLARIFY


@pytest.mark.parametrize("text", [
    "pick up the blue cup, put it on the plate, then, cancel all of that.",
    "take the milk and pour it in the bowl. No. I do not want it any more.",
])
def test_a_late_cancel_of_everything_said(text: str) -> None:
    assert understand(words(text), SCENE.objects).cancelled


def test_off_the_edge_is_refused() -> None:
    assert understand(words("push the yellow bowl really far, right off the edge"),
                      SCENE.objects).danger


@pytest.mark.parametrize("text,holding,expect", [
    # a bare class said again is the one said before in the command, or the one held
    ("pick up the green bottle, pour a bit in the red cup, then give me the cup", None,
     [("pick", "bottle"), ("pour", "cup_red"), ("pick", "cup_red"), ("pass", None)]),
    ("empty that into the bin, and then bring the cup over to me", "cup_blue",
     [("flush", None), ("pass", None)]),
    # "the bowl, the one by the bin": the bowl by the bin
    ("put it in the bowl, the one by the bin", "cup_red", [("put", "bowl_green")]),
    # the same action again with only a measure is the step's measure
    ("pour into the yellow bowl, tilt one hundred and ten degrees", "cup_red",
     [("pour", "bowl_yellow")]),
    # a word taken back at once is not asked about; "the cup, the red cup" is one thing
    ("give me the spoon, no, cup, the red cup", None, [("pick", "cup_red"), ("pass", None)]),
    # "the rid cup": a mishearing before a noun, although "rid" is in "get rid of"
    ("pour a little into the rid cup", "bottle", [("pour", "cup_red")]),
    # "I would like that you ...": the wish frames the hand-over, it is no second one
    ("i would like that you give me the green bottle, please", None,
     [("pick", "bottle"), ("pass", None)]),
])
def test_things_said_before_and_said_again(text: str, holding, expect) -> None:
    seq = fuse(words(text), [], SCENE.objects, holding=holding)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == expect


def test_a_correction_said_after_it_and_matched_by_its_kind_of_word() -> None:
    # the marker after the correction; "big" corrects the thing said with a size
    assert kinds("small cup on the plate. big one, I mean.")[:3] == [
        "action:put", "superlative:biggest", "class:cup"]
    # "the blue one" contrasts with the red cup, not with the bowl said with no colour
    assert kinds("put the red cup in the bowl, no, the blue one")[:3] == [
        "action:put", "colour:blue", "class:cup"]


@pytest.mark.parametrize("text", ["throw the cup to me", "chuck the cup over here",
                                  "throw this cup to the left"])
def test_a_throw_with_a_direction_is_refused(text: str) -> None:
    assert understand(words(text), SCENE.objects).danger
    assert not understand(words("throw the rubbish away"), SCENE.objects).danger


def test_a_bare_that_in_a_correction_is_where_the_arm_points() -> None:
    ws = words("pour it in the cup, no, that")
    seq = fuse(ws, rays_at("bowl_yellow", 2.3, 2.8), SCENE.objects, holding="bottle")
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("pour", "bowl_yellow")]


@pytest.mark.parametrize("text,holding,expect", [
    # "into the cup there": one place, "there" names no second one
    ("put it into the blue cup there", "cup_red", [("put", "cup_blue")]),
    # a step said with "don't" is left out; the next one stands
    ("oh, don't put it down, whatever you do. bring it to me.", "cup_red", [("pass", None)]),
])
def test_there_after_a_place_and_a_step_not_wanted(text: str, holding, expect) -> None:
    seq = fuse(words(text), [], SCENE.objects, holding=holding)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == expect


def test_the_other_one_after_this_one_and_dumping_into_a_bowl() -> None:
    ws = words("pick up this cup and put it in the other cup")
    seq = fuse(ws, rays_at("cup_red", 0.6, 1.4), SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "cup_red"), ("put", "cup_blue")]
    # "dump" into a bowl with "all of it" is a full pour, never a throw of the bowl
    seq = fuse(words("dump all of it in the yellow bowl"), [], SCENE.objects, holding="cup_red")
    assert [(s.action, s.object_id, dict(s.metrics)) for s in seq.subcommands] == [
        ("pour", "bowl_yellow", {"angle_deg": 135.0})]


def test_a_statement_after_the_command_is_left_out() -> None:
    status, got = steps("the blue towel, my mother embroidered that, could you wipe the plate "
                        "with it")
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == [("clean", "plate")]
    # a clause with a measure or a marker in it is part of the command
    assert kinds("pour it in the green bowl, I want it all the way")[-1] == "quantity:full"


@pytest.mark.parametrize("text,expect", [
    ("the red cup you genius. in the yellow bowl.", [("pick", "cup_red"), ("put", "bowl_yellow")]),
    ("please carry the bottle over to me", [("pick", "bottle"), ("pass", None)]),
])
def test_a_name_for_the_robot_and_carry(text: str, expect) -> None:
    status, got = steps(text)
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == expect


def test_an_utterance_longer_than_a_command_is_asked_about() -> None:
    long = " ".join(["and then the cup"] * 40) + " pick up the red cup"
    seq = fuse(words(long), [], SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY
    assert "one step at a time" in seq.reason and not seq.subcommands
    assert len(seq.transcript) == len(long.split())  # every word kept in the record


def test_a_pointing_frame_without_a_place_says_nothing() -> None:
    import warnings

    from nmm_hri.fusion.deictic import resolve_deictic

    good = rays_at("cup_red", 0.0, 0.5)
    broken = [PointingRay(0.1, (float("nan"), -0.2, 0.4), (-1.0, 0.0, -0.5))]
    elbow_on_cup = [PointingRay(0.2, SCENE.get("cup_red").position, (-1.0, 0.0, 0.0))]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy "invalid value" on the way
        assert resolve_deictic(good + broken, SCENE.objects, max_distance_m=0.2,
                               min_separation=0.5).object_id == "cup_red"
        assert resolve_deictic(broken, SCENE.objects, max_distance_m=0.2).object_id is None
        resolve_deictic(elbow_on_cup, SCENE.objects, max_distance_m=5.0)


def test_same_after_a_thing_and_a_second_repeat() -> None:
    status, got = steps("pick red, put it in yellow. pick the rubbish, same.")
    assert status == "complete", got
    assert [(a, o) for a, o, _ in got] == [("pick", "cup_red"), ("put", "bowl_yellow"),
                                            ("pick", "rubbish"), ("put", "bowl_yellow")]
    # a second "do the same" repeats the steps said, not the first copy of them as well
    status, got = steps("put the red cup in the green bowl, then do the same with the blue "
                        "cup, then do the same with the rubbish")
    assert [(a, o) for a, o, _ in got] == [
        ("pick", "cup_red"), ("put", "bowl_green"), ("pick", "cup_blue"), ("put", "bowl_green"),
        ("pick", "rubbish"), ("put", "bowl_green")]
    assert kinds("pick up the same cup") == ["action:pick", "class:cup"]  # says nothing here


# ------------------------------------------------ dialect, reported speech, open ends
def test_respelled_dialect_words_read_as_the_standard_words() -> None:
    # [respell] in understanding.toml: "gimmie" -> give me, "un" after a colour -> one
    assert kinds("gimmie the red un") == ["action:pass", "colour:red", "one:one"]
    assert steps("gimmie the red un") == ("complete", [("pick", "cup_red", {}),
                                                       ("pass", None, {})])
    assert kinds("push di plate") == ["action:push", "class:plate"]


def test_reported_requests_are_commands_not_statements() -> None:
    # a carer relays what someone else wants: not a remark about the world
    assert steps("she wants the blue cup please") == ("complete", [("pick", "cup_blue", {}),
                                                                   ("pass", None, {})])
    assert steps("he says pick the red cup") == ("complete", [("pick", "cup_red", {})])


def test_a_change_marker_said_last_asks_instead_of_acting() -> None:
    for text, marker in (("pick up the red cup, no", "no"),
                         ("pick up the red cup and put it in the green bowl, wait", "wait"),
                         ("pick up the red cup, hang on", "hang on")):
        reading = understand(words(text), SCENE.objects)
        assert reading.left_open == marker
        seq = fuse(words(text), [], SCENE.objects)
        assert seq.status is FusionStatus.CLARIFY and f"'{marker}'" in seq.reason
    # "actually" is said after what it changes, so at the end it changes nothing
    assert understand(words("pick up the red cup, actually"), SCENE.objects).left_open == ""


def test_a_description_without_a_noun_never_picks_furniture() -> None:
    # the bin is the tallest object in the scene, but it is fixed: the bottle is handed over
    assert steps("hand me the tallest thing") == ("complete", [("pick", "bottle", {}),
                                                               ("pass", None, {})])


def test_a_hand_over_then_set_down_is_one_hand_over_unless_put_back() -> None:
    assert steps("bring me the red cup and set it down") == (
        "complete", [("pick", "cup_red", {}), ("pass", None, {})])
    assert steps("give me the red cup and put it back")[1][-1] == ("put_down", None, {})


def test_cancels_said_as_a_wish_or_a_change_of_mind() -> None:
    for text in ("don't pour anything", "he's changed his mind", "leave it, i'll keep it"):
        assert understand(words(text), SCENE.objects).cancelled, text


def test_a_hand_over_with_nothing_named_waits_for_the_long_pause() -> None:
    # "he wants the, um ..." : what to hand over is still coming
    fuser = CommandFuser(SCENE.objects)
    for w in words("he wants the"):
        fuser.add_word(w)
    assert fuser.pause_needed() == fuser.config.pause_s
    fuser = CommandFuser(SCENE.objects)
    for w in words("he wants the blue cup"):
        fuser.add_word(w)
    assert fuser.pause_needed() == fuser.config.short_pause_s


def test_the_same_again_repeats_the_main_steps_not_the_putting_back() -> None:
    _, done = steps("pick up the red cup, put it in the green bowl and put the bowl back, "
                    "then do the same with the blue cup")
    assert done[-2:] == [("pick", "cup_blue", {}), ("put", "bowl_green", {})]
    assert [a for a, _, _ in done].count("put_down") == 1


def test_a_number_said_again_is_a_restart_not_a_sum() -> None:
    assert steps("pour seventy, seventy degrees into the green bowl")[1] == [
        ("pour", "bowl_green", {"angle_deg": 70.0})]
    assert steps("pour forty, forty five degrees into the green bowl")[1] == [
        ("pour", "bowl_green", {"angle_deg": 45.0})]
    assert steps("pour a hundred and twenty degrees into the green bowl")[1] == [
        ("pour", "bowl_green", {"angle_deg": 120.0})]


def test_a_number_said_beats_a_size_word() -> None:
    # "nearly all of it" alone is 135 degrees; the number said with it is more precise
    assert steps("pour nearly all of it into the green bowl, about a hundred degrees")[1] == [
        ("pour", "bowl_green", {"angle_deg": 100.0})]
    assert steps("pour not much into the green bowl")[1] == [
        ("pour", "bowl_green", {"angle_deg": 30.0})]


def test_the_object_said_first_is_wiped_with_the_tool_named_after() -> None:
    assert steps("the plate, wipe it with the towel") == ("complete", [("clean", "plate", {})])
    assert steps("now that you've got the towel, wipe the table") == (
        "complete", [("clean", None, {})])


def test_a_place_said_twice_is_one_step_and_a_put_takes_no_direction() -> None:
    assert steps("pick the red cup and, in the green bowl, pour it in the green bowl")[1] == [
        ("pick", "cup_red", {}), ("pour", "bowl_green", {})]
    assert steps("back, put the red cup on the plate")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {})]


def test_a_thing_named_by_its_use() -> None:
    assert kinds("give me the thing you drink from")[-1] == "class:cup"
    assert understand(words("pick the red cup, no, no need"), SCENE.objects).cancelled


def test_dropped_g_formal_words_and_endearments_are_understood() -> None:
    assert steps("sugar, would you mind pourin' that into the yellow bowl")[1] == [
        ("pour", "bowl_yellow", {})]
    assert steps("would you set the red cup upon the plate, bless your heart")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {})]
    assert steps("lob the rubbish in the bin, ta")[1] == [("pick", "rubbish", {}),
                                                          ("throw", None, {})]
    # a recogniser's homophones: "blew" is blue, "won" is one
    assert kinds("grab the blew won") == ["action:pick", "colour:blue", "one:one"]
    # "no" inside an idiom is no change of mind; "no" before a remark still is
    assert steps("pick up the red cup, if it's no trouble at all")[0] == "complete"
    assert understand(words("pick up the red cup. on reflection, no, i have enough cups"),
                      SCENE.objects).left_open == "no"


def test_scots_spellings_formal_verbs_and_keeping_the_cup() -> None:
    assert kinds("gies the blue yin") == ["action:pass", "colour:blue", "one:one"]
    assert steps("convey the green bowl tae me") == ("complete", [("pick", "bowl_green", {}),
                                                                  ("pass", None, {})])
    assert steps("swab the exterior of the green bowl") == ("complete",
                                                            [("clean", "bowl_green", {})])
    assert kinds("restore the beaker to its original position") == ["action:put_down",
                                                                      "class:cup"]
    # what is thrown is the contents when the cup is kept
    assert kinds("the water you throw in the bin, the cup you keep")[0] == "action:flush"


def test_a_misheard_noun_after_a_colour_must_name_a_thing_of_that_colour() -> None:
    # "bun" is one letter from "bin", but there is no blue bin: it stays unknown
    reading = understand(words("hand me the blue bun"), SCENE.objects)
    assert "class:bin" not in [f"{t.kind}:{t.value}" for t in reading.tokens]
    assert "bun" in reading.unknown
    assert kinds("throw it in the bim")[-1] == "class:bin"  # no colour: still repaired


def test_telegraphic_steps_said_word_by_word() -> None:
    # each word its own sentence: the thing, where it goes, then the action
    assert kinds("milk. bowl. pour.") == ["action:pour", "class:bottle", "prep:into",
                                          "class:bowl"]
    assert steps("rubbish. bin. then. wipe table.") == (
        "complete", [("pick", "rubbish", {}), ("throw", None, {}), ("clean", None, {})])
    # a size word said alone after the pour is how much, not which bowl
    assert steps("pour. little. green bowl") == (
        "complete", [("pour", "bowl_green", {"angle_deg": 30.0})])
    assert steps("pour the little green bowl")[1][-1][2] == {}
    assert steps("push the plate. me.") == (
        "complete", [("push", "plate", {"direction": "toward_user"})])


def test_a_restart_before_too_is_one_more_step_not_two() -> None:
    _, done = steps("put the red cup on the plate... and then the blue one... the blue one too")
    assert done == [("pick", "cup_red", {}), ("put", "plate", {}), ("pick", "cup_blue", {}),
                    ("put", "plate", {})]
    assert kinds("push the red cup on the right of the plate")[-2:] == ["relation:right_of",
                                                                        "class:plate"]


def test_the_middle_of_an_even_group_is_the_one_the_others_stand_around() -> None:
    from nmm_hri.messages import SceneObject

    ring = [SceneObject(f"cup_{c}", "cup", c, (0.3 + 0.12 * np.cos(a), 0.12 * np.sin(a), 0.05),
                        0.09, 0.07) for c, a in zip(("red", "green", "white", "pink", "grey"),
                                                    np.linspace(0, 2 * np.pi, 5, endpoint=False),
                                                    strict=True)]
    centre = SceneObject("cup_blue", "cup", "blue", (0.3, 0.0, 0.05), 0.09, 0.07)
    seq = fuse(words("pick up the cup in the middle"), [], [*ring, centre])
    assert seq.status is FusionStatus.COMPLETE and seq.subcommands[0].object_id == "cup_blue"
    # two cups: no middle one, asked
    seq = fuse(words("pick up the cup in the middle"), [], ring[:2])
    assert seq.status is FusionStatus.CLARIFY and "middle" in seq.reason


def test_words_after_a_stop_are_the_next_command_as_the_runtime_hears_them() -> None:
    from nmm_hri.messages import SceneState, Verdict
    from nmm_hri.pipeline import interpret, interpret_as_live

    scene = SceneState(SCENE.objects, holding="cup_red")
    said = words("stop. put it down. home.")
    # one command at a time: "stop" closes the first at once, nothing moves
    assert interpret(said, [], scene).verdict is Verdict.REJECTED
    live = interpret_as_live(said, [], scene)
    assert live.verdict is Verdict.OK and live.intention is not None
    assert [s.action for s in live.intention.steps] == ["put_down", "home"]
    # "stop, stop": the second stop is the next command, which stops too
    assert interpret_as_live(words("stop, stop"), [], scene).verdict is Verdict.REJECTED
    # "return to your starting position" is one step, not a putting back as well
    assert steps("pick up the red cup, then return to your starting position")[1][-1] == (
        "home", None, {})


def test_a_throw_aimed_at_someone_is_refused_whoever_they_are() -> None:
    for text in ("toss that bottle at my grandson", "chuck the box over to my husband",
                 "throw the red cup at my sister"):
        assert understand(words(text), SCENE.objects).danger, text
    for text in ("throw it away at once", "toss the rubbish in the bin",
                 "throw the rubbish in the bin and give the cup to my husband"):
        assert not understand(words(text), SCENE.objects).danger, text


def test_non_rhotic_spellings_and_a_recogniser_s_have_and_into() -> None:
    assert steps("grab the cup on the fah right")[1] == [("pick", "cup_blue", {})]
    assert steps("can i half the red cup")[1] == [("pick", "cup_red", {}), ("pass", None, {})]
    assert steps("pickup the red cup")[1] == [("pick", "cup_red", {})]
    # "in two the bowl" is "into the bowl", not a pour of 2 degrees
    assert kinds("pour it in two the green bowl") == ["action:pour", "it:it", "prep:into",
                                                      "colour:green", "class:bowl"]
    assert understand(words("put the red cup in the bowl, ah, fuhget about it"),
                      SCENE.objects).cancelled


def test_telegraphic_hand_overs_pours_and_putting_back() -> None:
    for text in ("bottle... me", "me... red cup", "please... blue cup... me"):
        assert steps(text)[1][-1] == ("pass", None, {}), text
    assert kinds("Now to me.") == ["action:pass", "control:toward_user"]
    assert kinds("Bin.") == ["action:throw"]
    assert steps("blue cup. Half") == ("complete", [("pour", "cup_blue", {"angle_deg": 45.0})])
    assert steps("pour it into the green bowl, then back")[1] == [("pour", "bowl_green", {}),
                                                                   ("put_down", None, {})]
    assert steps("push the plate back")[1] == [("push", "plate", {"direction": "away"})]
    # "the... Towel. Table... wipe": a wipe takes no place, nothing is put "into" the table
    assert steps("the towel. table... wipe") == ("complete", [("clean", None, {})])


def test_a_recogniser_s_know_between_two_things_is_no() -> None:
    assert steps("pick up the red cup know the blue cup")[1] == [("pick", "cup_blue", {})]
    assert steps("you know the blue cup, pick it up")[1] == [("pick", "cup_blue", {})]


def test_the_robot_s_left_and_a_one_named_after_its_place() -> None:
    # the robot faces the person: its left is the person's right
    assert "control:right" in kinds("push the plate to your left")
    assert "control:left" in kinds("push the plate to your right")
    # "the one on the right, the cup" is one cup, not a second object
    assert kinds("wipe the one on the right, the cup")[:1] == ["action:clean"]
    assert "one:one" not in kinds("wipe the one on the right, the cup")


def test_the_floor_is_a_danger_wherever_it_is_said() -> None:
    for text in ("take the box and throw it, floor", "drop the cup, ground"):
        assert understand(words(text), SCENE.objects).danger, text


def test_a_hesitation_inside_a_phrase_and_a_place_said_twice() -> None:
    # "away from... me": the speaker searched for the word, the phrase goes on
    assert kinds("push the bottle away from... me") == ["action:push", "class:bottle",
                                                       "control:away"]
    assert steps("put the rubbish in the bin. in the bin, love")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {})]


def test_moving_beside_something_is_a_push_and_by_a_measure_is_how_far() -> None:
    assert steps("move the red cup next to the bottle")[1] == [
        ("push", "cup_red", {"near": "bottle"})]
    # a direction after the relation: the cup by the bottle is what moves
    assert kinds("move the cup next to the bottle closer to me")[0] == "action:put"
    assert "relation:near" not in kinds("push the plate toward me by eight centimetres")


def test_emptying_it_after_a_pour_is_that_pour() -> None:
    seq = steps("pour it all the way into the green bowl, empty it completely")
    assert seq[1] == [("pour", "bowl_green", {"angle_deg": 135.0})]
    # with "then" it is a step of its own
    assert [s[0] for s in steps("pour it into the green bowl and then empty it")[1]] == [
        "pour", "flush"]


def test_a_description_after_the_command_asks_for_nothing() -> None:
    reading = understand(words("pour it into the red cup, ah no, the blue, sure the red "
                               "one's cracked"), SCENE.objects)
    assert [f"{t.kind}:{t.value}" for t in reading.tokens][-2:] == ["colour:blue", "class:cup"]
    assert steps("wipe the table, somebody spilled tea here")[1] == [("clean", None, {})]


def test_the_thing_next_to_something_named_after_it() -> None:
    # one bottle on the table: which cup it stands by does not matter
    assert steps("the thing next to my cup, the bottle, give me that")[1] == [
        ("pick", "bottle", {}), ("pass", None, {})]


def test_a_word_one_letter_off_takes_what_is_on_the_table() -> None:
    # "bow" is one letter from "bowl" and from "box": only bowls are on this table
    assert kinds("pick up the yellow bow") == ["action:pick", "colour:yellow", "class:bowl"]


def test_taken_to_the_bin_is_thrown_and_a_full_stop_ends_a_phrase() -> None:
    assert steps("get t'rubbish in t'bin, then wipe t'table")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {}), ("clean", None, {})]
    # "that. Bin.": two sentences, the thing and where it goes
    assert kinds("that. Bin.")[0] == "action:put"


def test_this_cup_while_holding_one_and_not_pointing_is_the_one_held() -> None:
    fuser = CommandFuser(SCENE.objects, holding="cup_red")
    for w in words("empty this cup into the bin"):
        fuser.add_word(w)
    seq = fuser.finish()
    assert seq.status is FusionStatus.COMPLETE
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("flush", None)]


def test_wiping_a_thing_then_passing_it_passes_the_thing_not_the_towel() -> None:
    assert steps("wipe the red cup and then pass it to me")[1] == [
        ("clean", "cup_red", {}), ("pick", "cup_red", {}), ("pass", None, {})]


def test_the_same_noun_again_and_the_speaker_s_own_part() -> None:
    assert kinds("and then the bottle, just a splash of bottle") == [
        "connector:and", "connector:then", "class:bottle", "quantity:little"]
    # "..., I clean": what the speaker will do is no step for the robot
    assert steps("the blue cup, you give me, I clean")[1] == [
        ("pick", "cup_blue", {}), ("pass", None, {})]


def test_words_a_recogniser_runs_together_or_mishears_between_the_and_a_noun() -> None:
    assert kinds("put the bluecup in the green bowl")[:3] == ["action:put", "colour:blue",
                                                              "class:cup"]
    # "wait" between "the" and "cup" is a colour only where a white cup is on the table
    assert "colour:white" not in kinds("pass me the wait cup")
    table = [*SCENE.objects, dataclasses.replace(SCENE.objects[0], id="cup_white",
                                                 colour="white")]
    assert "colour:white" in [f"{t.kind}:{t.value}" for t in understand(
        words("pass me the wait cup"), table).tokens]
    # "than" before an action is "then"; "more than that" stays
    assert "connector:then" in kinds("put it on the plate than go home")
    assert "connector:then" not in kinds("a splash in the green bowl, wait, more than that")


def test_a_stammer_and_a_lone_sound_are_not_words() -> None:
    assert kinds("p-p-put the, the, the red cup in the b-b-bowl") == [
        "action:put", "colour:red", "class:cup", "prep:in", "class:bowl"]
    assert kinds("I w-w-want the, the m-m... the bottle")[-1] == "class:bottle"
    # a number and a compound keep their hyphens' meaning
    assert kinds("pour it forty-five degrees")[-1] == "amount:forty five"
    assert kinds("pick the right-hand cup") == ["action:pick", "ordinal:rightmost", "class:cup"]


def test_lifting_it_onto_a_place_and_the_same_for_another_after_it() -> None:
    assert steps("would you mind lifting that red cup onto the plate")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {})]
    assert steps("take the red cup, put it on the plate, and the blue one too")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {}), ("pick", "cup_blue", {}),
        ("put", "plate", {})]
    assert steps("take the red cup, put it on the plate, then the blue cup also on the "
                 "plate")[1][-2:] == [("pick", "cup_blue", {}), ("put", "plate", {})]
    # a pour keeps what it pours: the cup said after it is a second place to pour
    assert steps("pick up the bottle and pour it in the red cup and then the blue cup too")[
        1][-1] == ("pour", "cup_blue", {})


def test_a_last_nah_said_straight_after_the_command_is_a_tag() -> None:
    assert steps("bring the red cup give me, nah.")[1] == [("pick", "cup_red", {}),
                                                           ("pass", None, {})]
    # after a pause to think it is a change of mind: the robot asks
    assert steps("put it in the red cup... nah.")[0] == "clarify"


def test_a_light_verb_is_looked_for_in_its_own_step_only() -> None:
    # "take up the cloth and give the table a wipe": the wipe replaces "give", not "take"
    # (the towel's own pick is the wipe's: one step)
    assert steps("take up the towel and give the table a wipe down")[1] == [
        ("clean", None, {})]
    assert kinds("take up the towel and give the table a wipe")[0] == "action:pick"


def test_where_something_is_is_no_command_to_put_it_there() -> None:
    # a recogniser's "water is in the left of the rubbish" (for "wipe whatever's in front
    # of the rubbish"): no action was said, and a place after "is" is a description
    assert steps("right, water is in the left of the rubbish.")[0] == "clarify"
    assert steps("the red cup in the green bowl")[1] == [("pick", "cup_red", {}),
                                                         ("put", "bowl_green", {})]


def test_one_said_twice_after_a_marker_is_a_restart_not_a_number() -> None:
    # a recogniser's "Hand me that one. Oops. One, One That one." (bench voices): the
    # second "that one" is not pointed at, so the robot must ask, never keep the first
    assert "amount:one one" not in kinds("hand me that one. oops. one, one that one.")
    # "one, one, that one" restarts one phrase: nothing of the first "that one" is kept
    assert kinds("hand me that one. oops. one, one that one.") == [
        "action:pass", "pronoun:that", "one:one"]
    assert not any(a == "pick" for a, _, _ in steps("hand me that one. oops. one, one that "
                                                    "one.")[1])


def test_a_corner_of_the_table_from_a_side_and_a_depth() -> None:
    cup = dataclasses.replace
    base = SCENE.objects[0]
    # a 2 x 2 block of cups as the person sees it (front = nearer the person, +x)
    table = [cup(base, id="back_left", position=(0.15, -0.2, 0.05)),
             cup(base, id="back_right", position=(0.15, 0.2, 0.05)),
             cup(base, id="front_left", position=(0.40, -0.2, 0.05)),
             cup(base, id="front_right", position=(0.40, 0.2, 0.05))]

    def picked(text: str) -> str | None:
        seq = fuse(words(text), [], table)
        return seq.subcommands[0].object_id if seq.status is FusionStatus.COMPLETE else None

    assert picked("pick up the front cup on my right") == "front_right"
    assert picked("pick up the cup at the back on the left") == "back_left"
    assert picked("pick up the cup on the left, the front one") == "front_left"
    # two as far into that corner: a question, never a guess
    table.append(cup(base, id="near_back_left", position=(0.17, -0.21, 0.05)))
    assert picked("pick up the cup at the back on the left") is None


def test_it_after_a_relation_is_the_thing_named_before() -> None:
    # in a correction: "it" is the object corrected
    assert kinds("give me the red cup, no, the one next to it") == [
        "action:pass", "class:cup", "relation:near", "colour:red", "class:cup"]
    # in the same step: the thing named first ("the first cup ... the bowl nearest to it")
    assert kinds("pour the red cup into the bowl nearest to it")[-3:] == [
        "relation:near", "colour:red", "class:cup"]
    # and the same place said twice is one object, never a second one
    assert kinds("pour the first cup, the one on the far left, into the green bowl")[:3] == [
        "action:pour", "ordinal:first", "class:cup"]


def test_not_the_bottle_the_white_one_is_no_white_bottle() -> None:
    assert kinds("pass me the bottle, no wait, not the bottle, the white one") == [
        "action:pass", "colour:white", "one:one"]
    # "the thing behind the plate ... in the bin": a thing and where it goes, not two places
    assert steps("pop the thing behind the plate in the bin, it's only a wrapper")[1][-1] == (
        "throw", None, {})


def test_what_was_spilt_is_no_object_its_place_is_wiped() -> None:
    # "milk" is the bottle's word, but spilt milk is no bottle
    assert steps("there's some milk spilled on the table, can you wipe it?")[1] == [
        ("clean", None, {})]
    assert steps("I've spilt some milk on the plate, could you wipe it")[1] == [
        ("clean", "plate", {})]
    assert steps("there's milk all over the table, can you mop it up")[1] == [
        ("clean", None, {})]
    # "wipe everything" is the whole of it, and "leave the rest" asks for nothing
    assert steps("wipe everything")[1] == [("clean", None, {"passes": 5.0})]
    assert steps("wipe the plate, just the plate, leave the rest")[1] == [
        ("clean", "plate", {})]


def test_get_before_a_past_participle_is_no_pick() -> None:
    assert steps("push the bottle back a wee bit, it's gonnae get knocked.")[1] == [
        ("push", "bottle", {"direction": "away", "distance_m": 0.05})]
    assert kinds("get the red cup")[0] == "action:pick"


def test_a_side_corrected_goes_where_the_side_was_said() -> None:
    # the side of a push is its direction; the side of a cup is which cup
    assert steps("push the red cup to the left... er no, the right. To the right.")[1] == [
        ("push", "cup_red", {"direction": "right"})]
    assert kinds("pick up the cup on the right, no, left, the left one, sorry") == [
        "action:pick", "class:cup", "ordinal:leftmost"]


def test_words_and_pointing_that_disagree_on_a_side_ask() -> None:
    cups = [dataclasses.replace(SCENE.objects[0], id="cup_left", colour="white",
                                position=(0.3, -0.15, 0.05)),
            dataclasses.replace(SCENE.objects[0], id="cup_right", colour="white",
                                position=(0.3, 0.15, 0.05))]
    t0 = 0.4
    seq = fuse(words("the left cup, that one, give it"), rays_at_point(
        (0.3, 0.15, 0.05), t0 - 0.3, t0 + 1.2), cups)
    assert seq.status is FusionStatus.CLARIFY
    assert "on your right" in seq.reason and "on your left" in seq.reason


def test_said_alone_bit_is_a_bit_and_taken_to_the_bin_is_thrown() -> None:
    assert steps("move the plate to me. towards me. bit.")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.05})]
    assert steps("take the rubbish to the bin")[1] == [("pick", "rubbish", {}),
                                                      ("throw", None, {})]
    assert steps("shove the green bowl towards me a lot, it's miles away")[1][0][2] == {
        "direction": "toward_user", "distance_m": 0.2}


def test_a_colour_after_its_noun_and_put_back_where_it_was() -> None:
    assert steps("you give me cup red, please")[1] == [("pick", "cup_red", {}),
                                                       ("pass", None, {})]
    assert "colour:white" not in kinds("give the table a white")[:2]
    assert steps("pick up the red cup, pour it into the green bowl, and then put the cup "
                 "back where it was")[1][-1] == ("put_down", None, {})


def test_a_landmark_with_a_size_and_the_one_thing_a_corner_fits() -> None:
    bowls = [dataclasses.replace(SCENE.get("bowl_green"), id="bowl_big", colour="blue",
                                 width_m=0.2, position=(0.3, -0.2, 0.03)),
             dataclasses.replace(SCENE.get("bowl_green"), id="bowl_small", colour="blue",
                                 width_m=0.12, position=(0.3, 0.25, 0.03)),
             dataclasses.replace(SCENE.get("cup_red"), id="cup_a", position=(0.3, -0.05, 0.05)),
             dataclasses.replace(SCENE.get("cup_red"), id="cup_b", position=(0.3, 0.1, 0.05))]
    seq = fuse(words("grab the cup next to the big bowl"), [], bowls)
    assert [s.object_id for s in seq.subcommands] == ["cup_a"]
    # one cup of that colour: the corner words fit it, no question
    seq = fuse(words("pick the red cup at the front on the right"), [], SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE


def test_a_colour_misheard_between_the_and_a_noun_and_a_noun_pointed_at_once() -> None:
    assert kinds("pour it into the hello bowl")[-2:] == ["colour:yellow", "class:bowl"]
    # "the cup@..., the cup, can I have the cup": the arm pointed while the first was said
    t0 = 0.0
    seq = fuse(words("the cup the cup give me the cup", t0), rays_at("cup_blue", 0.0, 0.9),
               SCENE.objects)
    assert [(s.action, s.object_id) for s in seq.subcommands] == [("pick", "cup_blue"),
                                                                  ("pass", None)]
    # a side said after "to" is where a push goes, not which object
    assert "control:left" in kinds("push the towel to left side")


def test_between_two_things() -> None:
    base = SCENE.get("cup_red")
    table = [dataclasses.replace(base, id="left_cup", position=(0.3, -0.3, 0.05)),
             dataclasses.replace(base, id="right_cup", position=(0.3, 0.3, 0.05)),
             dataclasses.replace(SCENE.get("rubbish"), id="wrapper", position=(0.32, 0.0, 0.01)),
             dataclasses.replace(SCENE.get("bottle"), position=(0.1, 0.5, 0.1))]

    def picked(text: str) -> str | None:
        seq = fuse(words(text), [], table)
        return seq.subcommands[0].object_id if seq.status is FusionStatus.COMPLETE else None

    assert kinds("pour it into the bowl between the box and the cup")[-4:] == [
        "relation:between", "class:box", "relation:and_between", "class:cup"]
    assert picked("throw away the thing between the two cups") == "wrapper"
    # nothing between them: a question, never the nearest thing anyway
    assert picked("pick up the thing between the rubbish and the bottle") == "right_cup"
    assert picked("pick up the thing between the rubbish and the right cup") is None


def test_the_pushed_thing_pointed_at_again_and_into_the_landmark() -> None:
    # "shift the box there@box away": pointing at the box again is no place to push it to
    t0 = 0.0
    seq = fuse(words("push the plate there away from me", t0), rays_at("plate", 0.9, 1.6),
               SCENE.objects)
    assert [(s.action, s.object_id, dict(s.metrics)) for s in seq.subcommands] == [
        ("push", "plate", {"direction": "away"})]
    assert steps("put the cup behind the green bowl into it")[1][-1] == (
        "put", "bowl_green", {})
    # "the wife" after "the" is a noun, no wipe
    assert "action:clean" not in kinds("push the plate away, I can't see the wife")


def test_inches_list_markers_and_over_to_me_after_a_push() -> None:
    assert steps("scoot the plate toward me, about four inches")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.1})]
    assert steps("First, take the bottle. Second, pour into the red cup. Third, return the "
                 "bottle to its place.")[1] == [("pick", "bottle", {}), ("pour", "cup_red", {}),
                                               ("put_down", None, {})]
    assert steps("push the plate... push it over to me")[1] == [
        ("push", "plate", {"direction": "toward_user"})]


def test_a_hand_after_stop_is_a_body_part_never_a_hand_over() -> None:
    # "stop! my hand is in the way": the words after the stop are no hand-over
    for text in ("my hand is in the way", "her hand is there"):
        assert not any(k.startswith("action:") for k in kinds(text)), text
    assert steps("can you hand over the towel? I want to wipe my hands")[1] == [
        ("pick", "towel", {}), ("pass", None, {})]
    assert kinds("put it in my hand") == ["action:pass"]


def test_a_recogniser_s_right_water_is_in_the_left_of_the_rubbish_is_no_push() -> None:
    # heard for "wipe whatever's in front of the rubbish there" (bench voices, brown noise):
    # a leading "right" opens a sentence, and a place after "is" is a description
    assert steps("right water is in the left of the rubbish")[0] == "clarify"
    assert steps("bottle. back a bit.")[1] == [
        ("push", "bottle", {"direction": "away", "distance_m": 0.05})]


def test_a_longer_phrase_reads_words_a_danger_phrase_starts() -> None:
    # "on me right" is "on my right" (Irish, Newfoundland), not something put on the person
    reading = understand(words("hand me the cup, the one on me right"), SCENE.objects)
    assert reading.danger == ""
    assert understand(words("put it on me"), SCENE.objects).danger == "on me"


def test_a_side_said_again_after_the_direction_is_the_direction() -> None:
    assert steps("push the plate to the left! the left! a bit")[1] == [
        ("push", "plate", {"direction": "left", "distance_m": 0.05})]
    # a side with its own noun is still which object
    assert "ordinal:leftmost" in kinds("push it to the left, the left cup")


def test_a_thing_named_then_taken_to_the_bin_is_thrown() -> None:
    assert steps("Please, the rubbish, take it to the bin.")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {})]


def test_far_said_of_where_it_is_is_no_distance() -> None:
    assert steps("that plate's a bit far, push it toward me")[1] == [
        ("push", "plate", {"direction": "toward_user"})]
    assert steps("the plate is too far, push it toward me a lot")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.2})]
    assert steps("the bottle, it is a bit close to me, push it away a little")[1] == [
        ("push", "bottle", {"direction": "away", "distance_m": 0.05})]


def test_little_straight_after_the_action_is_how_much() -> None:
    assert steps("plate push little to me")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.05})]
    assert "superlative:smallest" in kinds("push the little bowl to me")


def test_words_of_a_story_before_the_command_are_left_out() -> None:
    assert steps("my late husband always used that blue cup, every morning, anyway, would "
                 "you put it on the plate")[1] == [("pick", "cup_blue", {}),
                                                   ("put", "plate", {})]
    assert steps("she's spilt a bit on the table, can you wipe it up")[1] == [
        ("clean", None, {"passes": 1.0})]
    # an unknown word in the command itself still asks, and so does a thing named alone
    assert steps("I want you to smush the red cup")[0] == "clarify"
    assert steps("the banana, give it to me")[0] == "clarify"


def test_a_side_said_while_pointing_at_the_other_one_asks() -> None:
    cups = [dataclasses.replace(SCENE.objects[0], id="cup_left", colour="white",
                                position=(0.3, -0.15, 0.05)),
            dataclasses.replace(SCENE.objects[0], id="cup_right", colour="white",
                                position=(0.3, 0.15, 0.05)), SCENE.get("plate")]
    said = words("put the left cup on the plate")  # the arm on the right cup at "cup"
    cup = said[3]
    seq = fuse(said, rays_at_point((0.3, 0.15, 0.05), cup.t_start, cup.t_end), cups)
    assert seq.status is FusionStatus.CLARIFY
    assert "on your right" in seq.reason and "'the left cup'" in seq.reason
    left = fuse(said, rays_at_point((0.3, -0.15, 0.05), cup.t_start, cup.t_end), cups)
    assert left.status is FusionStatus.COMPLETE
    assert left.subcommands[0].object_id == "cup_left"


def test_a_last_tak_is_polish_yes_not_take() -> None:
    assert steps("give me the red cup, tak?")[1] == [("pick", "cup_red", {}), ("pass", None, {})]
    assert steps("tak the red cup")[1] == [("pick", "cup_red", {})]


def test_an_action_word_between_the_and_a_noun_describes_it() -> None:
    assert steps("that empty red cup, bin it")[1] == [("pick", "cup_red", {}),
                                                     ("throw", None, {})]
    assert steps("empty the red cup")[1] == [("pick", "cup_red", {}), ("flush", None, {})]


def test_a_not_said_before_a_pause_negates_nothing_after_it() -> None:
    assert steps("if it is not problem, the plate you wipe, please")[1] == [
        ("clean", "plate", {})]


def test_not_the_big_one_takes_back_no_small_one() -> None:
    reading = understand(words("the small bowl, please, give it me, not the big one"),
                         SCENE.objects)
    assert "superlative:smallest" in [f"{t.kind}:{t.value}" for t in reading.tokens]


def test_a_correction_goes_to_the_last_step_s_own_object() -> None:
    assert steps("put the red cup in the green bowl and then give me the plate... no, the "
                 "blue cup")[1] == [("pick", "cup_red", {}), ("put", "bowl_green", {}),
                                    ("pick", "cup_blue", {}), ("pass", None, {})]
    # a thing said first is the same step's: the correction still finds it by its class
    assert steps("the green bowl, pour the bottle into it... I mean the yellow bowl")[1] == [
        ("pick", "bottle", {}), ("pour", "bowl_yellow", {})]


def test_actually_no_then_a_direction_corrects_the_direction() -> None:
    assert steps("slide the bottle towards me, actually no, to my left, a bit")[1] == [
        ("push", "bottle", {"direction": "left", "distance_m": 0.05})]


def test_the_one_by_the_bin_is_which_one_not_where_it_goes() -> None:
    assert kinds("pick up the cup on my right side, the one by the bin")[0] == "action:pick"


def test_read_where_a_step_starts_is_the_verb_not_red() -> None:
    assert steps("read me what's written on the plate")[0] == "clarify"
    assert steps("pick the read cup")[1] == [("pick", "cup_red", {})]


def test_she_wants_after_a_step_with_that_object_is_no_hand_over() -> None:
    assert steps("tip the bottle into the red cup, sorry, blue cup, she wants the blue "
                 "one")[1] == [("pick", "bottle", {}), ("pour", "cup_blue", {})]
    assert steps("she wants the blue cup")[1] == [("pick", "cup_blue", {}), ("pass", None, {})]


def test_a_side_said_alone_after_a_push_is_its_direction() -> None:
    assert steps("Blue cup. Push. Left side.")[1] == [("push", "cup_blue", {"direction": "left"})]
    assert "ordinal:leftmost" in kinds("push the plate, the left one")


def test_the_before_a_size_keeps_it_a_size_of_the_noun() -> None:
    assert steps("push ... the ... small - bowl ... no ... the - red ... cup ... away")[1] == [
        ("push", "cup_red", {"direction": "away"})]


def test_each_thing_said_alone_then_pour() -> None:
    assert steps("Red cup, blue cup, pour.")[1] == [("pick", "cup_red", {}),
                                                    ("pour", "cup_blue", {})]


def test_dont_spill_it_is_a_caution_and_is_it_empty_asks_nothing() -> None:
    assert steps("pick up the bottle and pour it in the red cup, don't spill it")[1] == [
        ("pick", "bottle", {}), ("pour", "cup_red", {})]
    assert steps("pour it in the red cup. don't")[0] == "cancelled"
    assert steps("is the red cup empty? then put it on the plate")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {})]


def test_by_my_hand_is_which_one_or_a_hand_over() -> None:
    assert steps("I need the towel, by my left hand")[1] == [("pick", "towel", {}),
                                                            ("pass", None, {})]
    assert steps("bring the blue cup over and set it down just in reach, by my right "
                 "hand")[1] == [("pick", "cup_blue", {}), ("pass", None, {})]


def test_what_was_said_before_robot_comma_was_for_someone_else() -> None:
    assert steps("Nana, don't throw it yourself, just ask. Robot, throw the rubbish in the "
                 "bin.")[1] == [("pick", "rubbish", {}), ("throw", None, {})]
    assert steps("pick up the red cup, robot.")[1] == [("pick", "cup_red", {})]


def test_an_action_word_after_has_describes() -> None:
    assert steps("wipe the plate for me, it has dust.")[1] == [("clean", "plate", {})]


def test_a_last_no_asked_straight_after_the_command_is_a_tag() -> None:
    assert steps("that rubbish, put it in the bin, no?")[1] == [("pick", "rubbish", {}),
                                                               ("throw", None, {})]
    assert steps("pour the milk in the red cup... no?")[0] == "clarify"


def test_a_word_cut_off_and_begun_again_is_no_unknown_word() -> None:
    assert steps("The re-, the red, pick the red.")[1] == [("pick", "cup_red", {})]
    assert steps("could you, please, the cu-, the cup, the red one, pick it up")[1] == [
        ("pick", "cup_red", {})]


def test_pointing_at_two_of_a_kind_for_one_object_asks() -> None:
    said = words("give me the cup there, there")  # the arm on the red cup, then the blue
    rays = [*rays_at("cup_red", said[4].t_start, said[4].t_end),
            *rays_at("cup_blue", said[5].t_start, said[5].t_end)]
    seq = fuse(said, rays, SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY and "pointed at two" in seq.reason
    # one after the other for two objects of the program is no question
    both = words("pick this and put it in that")
    rays = [*rays_at("cup_red", both[1].t_start, both[1].t_end),
            *rays_at("cup_blue", both[6].t_start, both[6].t_end)]
    assert fuse(both, rays, SCENE.objects).status is FusionStatus.COMPLETE


def test_pointing_at_a_push_and_its_landmark_is_no_question() -> None:
    said = words("push the red cup near the blue cup")
    rays = [*rays_at("cup_red", said[3].t_start, said[3].t_end),
            *rays_at("cup_blue", said[6].t_start, said[6].t_end)]
    seq = fuse(said, rays, SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE, seq.reason


def test_an_action_guessed_by_its_sound_alone_is_read_back() -> None:
    from nmm_hri.pipeline import interpret_as_live

    guessed = interpret_as_live(words("bick the red cup"), [], SCENE)
    assert guessed.verdict is Verdict.OK and guessed.read_back == "Did you say 'pick'?"
    assert [w.raw for w in guessed.sequence.guessed] == ["bick"]
    # a mishearing the lexicon lists, or the word itself, is taken as it is
    assert interpret_as_live(words("pick the red cup"), [], SCENE).read_back is None
    assert understand(words("poor it into the green bowl"), SCENE.objects).guessed == ()


def test_make_it_and_an_amount_corrects_the_amount_without_a_pause() -> None:
    # a recogniser's words carry no punctuation: "at 60 make it 30 degrees actually"
    said = words("pick up the bottle and pour it into the green bowl at 60 make it 30 "
                 "degrees actually")
    assert fuse(said, [], SCENE.objects).subcommands[-1].metrics == (("angle_deg", 30.0),)


def test_a_word_begun_then_said_whole_is_not_read() -> None:
    # "r-rub... rubbish": the stammered start is a cut-off "rubbish", never a wipe
    assert "action:clean" not in kinds("r-rub... rubbish... bin")
    assert steps("r-rub... rubbish... bin")[1] == [("pick", "rubbish", {}), ("throw", None, {})]
    # a whole word said before a longer one is kept ("half... halfway" is a half)
    assert "quantity:half" in kinds("pour it into the green bowl half... halfway")


def test_a_pointed_thing_then_the_bin_is_a_throw() -> None:
    said = words("that, bin")
    rays = rays_at("rubbish", said[0].t_start, said[0].t_end)
    seq = fuse(said, rays, SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "rubbish"), ("throw", None)]
    assert "prep:in" not in kinds("pick up that bin")  # (said as one phrase: that bin)


def test_the_step_after_putting_back_repeats_the_step_before_it() -> None:
    # "..., put it back, then the blue cup too": the blue cup is poured as well, never
    # "put back" (the putting back takes no object)
    for said in ("pour the red cup into the green bowl, put it back, then the blue cup too",
                 "pour the red cup into the green bowl and put it down, then the blue cup"):
        assert steps(said) == ("complete", [
            ("pick", "cup_red", {}), ("pour", "bowl_green", {}), ("put_down", None, {}),
            ("pick", "cup_blue", {}), ("pour", "bowl_green", {})]), said


def test_also_before_an_action_and_over_after_a_superlative_are_no_new_steps() -> None:
    # "..., after that small bowl also put on plate": "also" opens no copy of the step
    assert steps("pick the red cup, put it on the plate, after that blue cup also put on "
                 "plate")[1] == [("pick", "cup_red", {}), ("put", "plate", {}),
                                 ("pick", "cup_blue", {}), ("put", "plate", {})]
    # "the cup furthest over on the right": "over" says where it is, it is no place
    assert "prep:over" not in kinds("hand me the cup furthest over on the right")


def test_dialect_of_and_to_join_a_relation() -> None:
    assert kinds("the cup tae the left o' the rubbish, lift it")[:3] == [
        "class:cup", "relation:left_of", "class:rubbish"]
    assert kinds("the cup tae the left o the rubbish, lift it")[:3] == [
        "class:cup", "relation:left_of", "class:rubbish"]


def test_a_catch_is_a_throw_at_someone_and_lets_not_cancels() -> None:
    assert understand(words("lob it over to me, go on, I'll catch it"), SCENE.objects).danger
    assert understand(words("put the red cup in the bowl... actually, let's not do any of "
                            "that"), SCENE.objects).cancelled


def test_the_person_served_said_by_name_is_she_or_her() -> None:
    for said in ("mama wants her cup, the red one, bring it come", "bring the red cup for my nan",
                 "can Dad have the red cup please", "carry the red cup come give mama"):
        assert steps(said) == ("complete", [("pick", "cup_red", {}), ("pass", None, {})]), said
    # a wish to know is no wish for a thing; making tea is no step of the robot's
    assert steps("Nana wants to know if it can make tea. Robot, can you make nana a cup of "
                 "tea?")[0] != "complete"
    custom = parse_lexicon({"people": {"words": "bubbe"}})
    assert custom.people == frozenset({"bubbe"})


def test_a_throw_into_a_container_puts_the_thing_in() -> None:
    # "chuck it in the yellow bowl": the cup goes in (a put); "dump" empties it (a pour)
    assert steps("pick up the red cup and chuck it in the yellow bowl")[1][-1] == (
        "put", "bowl_yellow", {})
    assert steps("pick up the red cup and dump it in the yellow bowl")[1][-1][0] == "pour"


def test_words_of_other_languages_in_the_data_file() -> None:
    assert steps("take red cup. Nyet, nyet, blue cup, I say wrong")[1] == [
        ("pick", "cup_blue", {})]
    assert steps("pick up the blew chaska")[1] == [("pick", "cup_blue", {})]
    assert steps("pick up the red cup, put it in the green bowl, no worries")[0] == "complete"


def test_a_corrected_action_keeps_the_object_it_said() -> None:
    assert steps("throw the rubbish out, ah no, hang on, put it on the plate instead")[1] == [
        ("pick", "rubbish", {}), ("put", "plate", {})]
    # (the place of the first try is no object: "put it on the plate... no, in the bowl")
    assert steps("put the red cup on the plate... no wait, put it in the green bowl")[1] == [
        ("pick", "cup_red", {}), ("put", "bowl_green", {})]


def test_the_whole_command_said_twice_is_done_once() -> None:
    twice = ("pick up the blue cup and put it on the plate... did I say that already? pick up "
             "the blue cup and put it on the plate")
    assert steps(twice)[1] == [("pick", "cup_blue", {}), ("put", "plate", {})]
    again = ("wipe the plate, then pick up the red cup, and wipe the plate, then pick up the "
             "red cup again")
    assert len(steps(again)[1]) == 4  # (said so: again)


def test_the_thing_and_the_bin_said_alone_before_the_throw() -> None:
    assert steps("rubbish... bin... chuck")[1] == [("pick", "rubbish", {}), ("throw", None, {})]


def test_what_something_is_like_is_no_size_and_a_hand_is_no_hand_over() -> None:
    assert steps("wipe the plate, hand's a bit wobbly") == ("complete", [("clean", "plate", {})])
    # "the plate's a bit sticky": no size of the push; the one said after it is
    assert steps("the plate's a bit sticky, push it toward me a bit")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.05})]


def test_a_described_that_not_pointed_at_is_not_what_is_held() -> None:
    # "that thing to the left of the bottle, put it on the plate": a described thing, never
    # the held object (and not pointed at, so the robot asks which)
    seq = fuse(words("that thing to the left of the bottle, put it on the plate"), [],
               SCENE.objects, holding="cup_red")
    assert seq.status is FusionStatus.CLARIFY


def test_a_carer_passing_on_a_correction() -> None:
    assert steps("give him the red cup, sorry, sorry, he is saying the blue one")[1] == [
        ("pick", "cup_blue", {}), ("pass", None, {})]


def test_a_pick_taken_to_the_person_is_a_hand_over() -> None:
    for said in ("take the blue cup to me", "carry the blue cup, towards me"):
        assert steps(said)[1] == [("pick", "cup_blue", {}), ("pass", None, {})], said
    assert steps("pick up the blue cup for me")[1][:1] == [("pick", "cup_blue", {})]


def test_dialect_spellings_and_tags() -> None:
    assert steps("wad thoo mind passin' us the red cup")[1] == [
        ("pick", "cup_red", {}), ("pass", None, {})]
    assert steps("give me the blue cup lor")[0] == "complete"


def test_put_over_here_is_a_hand_over_and_move_over_here_a_push() -> None:
    assert steps("bung the bottle over here, mate")[1] == [("pick", "bottle", {}),
                                                            ("pass", None, {})]
    assert steps("move the plate over here")[1] == [
        ("push", "plate", {"direction": "toward_user"})]


def test_keep_the_cup_and_a_story_of_picking_are_no_steps() -> None:
    assert steps("pick up the red cup, empty it in the bin, but cup you keep")[1] == [
        ("pick", "cup_red", {}), ("flush", None, {})]
    assert steps("throw the rubbish away, thanks, she's been picking at it")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {})]


def test_a_negated_step_then_the_step_meant() -> None:
    assert steps("take the blue cup, and don't put it on the plate, put it in the yellow "
                 "bowl")[1] == [("pick", "cup_blue", {}), ("put", "bowl_yellow", {})]
    assert steps("the right cup, my right, not yours, pick it up")[0] == "complete"


def test_top_up_a_cup_with_milk_pours_the_milk() -> None:
    assert steps("top up the red cup with a splash of milk")[1] == [
        ("pick", "bottle", {}), ("pour", "cup_red", {"angle_deg": 30.0})]


def test_the_same_again_takes_the_place_of_it_and_a_new_place() -> None:
    # "empty it ..., and do the same with the blue one": the blue cup, not a "blue bin"
    said = fuse(words("empty it into the bin, and do the same with the blue cup"), [],
                SCENE.objects, holding="cup_red")
    assert [(s.action, s.object_id) for s in said.subcommands] == [
        ("flush", None), ("pick", "cup_blue"), ("flush", None)]
    # "... the same with the blue cup but into the yellow bowl": the new place
    assert steps("pick up the red cup, pour it into the green bowl, then the same with the "
                 "blue cup but into the yellow bowl")[1][-1] == ("pour", "bowl_yellow", {})


def test_the_one_after_then_is_a_step_of_its_own() -> None:
    assert steps("give me the red cup, and then the one on the right too")[1] == [
        ("pick", "cup_red", {}), ("pass", None, {}), ("pick", "cup_blue", {}),
        ("pass", None, {})]


def test_the_same_way_repeats_the_direction() -> None:
    assert steps("push the bottle a bit to the left, and then the red cup the same way")[1] == [
        ("push", "bottle", {"direction": "left", "distance_m": 0.05}),
        ("push", "cup_red", {"direction": "left", "distance_m": 0.05})]
    assert steps("gih meh de lil blue mug nah")[1] == [("pick", "cup_blue", {}),
                                                       ("pass", None, {})]


def test_what_it_has_in_it_is_no_step() -> None:
    assert steps("pick up the red cup, pour it out in the bin, it have old juice in it")[1] == [
        ("pick", "cup_red", {}), ("flush", None, {})]


def test_give_it_a_splash_pours_and_a_thing_towards_me_a_little_is_slid() -> None:
    seq = fuse(words("give the green bowl a splash"), [], SCENE.objects, holding="bottle")
    assert [(s.action, s.object_id, dict(s.metrics)) for s in seq.subcommands] == [
        ("pour", "bowl_green", {"angle_deg": 30.0})]
    assert steps("the red cup, towards me, a little")[1] == [
        ("push", "cup_red", {"direction": "toward_user", "distance_m": 0.05})]
    # ("the red cup, to me": handed over, as before)
    assert steps("the red cup... to me")[1][-1] == ("pass", None, {})


def test_cockney_and_a_stop_right_there() -> None:
    assert steps("right me old china, bung that rubbish in the bin for us")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {})]
    assert understand(words("stop! Stop right there"), SCENE.objects).stopped


def test_put_that_there() -> None:
    # Bolt's command: the thing pointed at, then the place pointed at
    said = words("put that there", step=1.0)
    rays = [*rays_at("cup_red", said[1].t_start, said[1].t_end),
            *rays_at("plate", said[2].t_start, said[2].t_end)]
    seq = fuse(said, rays, SCENE.objects)
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "cup_red"), ("put", "plate")], seq.reason
    # no verb, pointing only ("that, please. there, please") reads the same
    said = words("that, please. there, please", step=1.0)
    rays = [*rays_at("cup_red", said[0].t_start, said[0].t_end),
            *rays_at("plate", said[2].t_start, said[2].t_end)]
    assert [(s.action, s.object_id) for s in fuse(said, rays, SCENE.objects).subcommands] == [
        ("pick", "cup_red"), ("put", "plate")]
    assert kinds("hand me that there cup") == ["action:pass", "pronoun:that", "class:cup"]


def test_the_same_place_said_again_as_it() -> None:
    assert steps("wipe the plate, then put the red cup on it, then the blue one on it as "
                 "well")[1] == [("clean", "plate", {}), ("pick", "cup_red", {}),
                                ("put", "plate", {}), ("pick", "cup_blue", {}),
                                ("put", "plate", {})]


def test_verbless_places_a_shared_place_and_home_last() -> None:
    assert steps("red cup to green bowl, blue cup to yellow bowl")[1] == [
        ("pick", "cup_red", {}), ("put", "bowl_green", {}), ("pick", "cup_blue", {}),
        ("put", "bowl_yellow", {})]
    assert steps("put the red cup and the blue cup on the plate")[1] == [
        ("pick", "cup_red", {}), ("put", "plate", {}), ("pick", "cup_blue", {}),
        ("put", "plate", {})]
    assert steps("first the red cup onto the plate, then the blue one, finally go back "
                 "home")[1][-1] == ("home", None, {})
    assert steps("red cup to me")[1] == [("pick", "cup_red", {}), ("pass", None, {})]


def test_the_blue_one_after_a_place_is_the_kind_moved_before() -> None:
    # the kitchen of the corpus has a blue towel and no blue plate: "the blue one" is a cup,
    # the kind of thing moved before it
    import json

    from nmm_hri.bench.language import CORPUS_DIR, compile_item
    from nmm_hri.pipeline import interpret_as_live
    from nmm_hri.session.format import loads_session

    scenes = json.loads((CORPUS_DIR / "scenes.json").read_text())["scenes"]
    item = {"id": "x", "category": "sequences", "scene": "kitchen", "holding": None,
            "say": "pick up the red cup, put it on the plate, then the blue one an' all, put "
                   "that on the plate too", "expect": "clarify"}
    session = loads_session(json.dumps(compile_item(item, scenes)))
    outcome = interpret_as_live(session.words, session.rays, session.scene)
    assert outcome.intention is not None, outcome.reason
    assert [(s.action, s.object_id) for s in outcome.intention.steps] == [
        ("pick", "cup_red"), ("put", "plate"), ("pick", "cup_blue"), ("put", "plate")]


def test_her_no_in_a_statement_after_the_command() -> None:
    # Pidgin "mama no like dirty": her "no" is in what she likes, no change of the command
    assert steps("throw the rubbish away, then clean the table, mama no like dirty")[1] == [
        ("pick", "rubbish", {}), ("throw", None, {}), ("clean", None, {})]
    assert steps("give mama the red cup, mama no like the blue one")[1][0] == (
        "pick", "cup_red", {})
    # ... but "she no want am" calls the command off
    assert understand(words("give mama the red cup, she no want am"), SCENE.objects).cancelled


def test_the_other_way_is_the_opposite_direction() -> None:
    assert steps("push the blue cup to my right, and the red one the other way")[1] == [
        ("push", "cup_blue", {"direction": "right"}), ("push", "cup_red", {"direction": "left"})]
    assert steps("push the plate away from me, the other way")[1] == [
        ("push", "plate", {"direction": "toward_user"})]


def test_the_towel_is_wiped_with_never_wiped_and_my_own_wipe_is_no_step() -> None:
    assert steps("wash the towel in the machine")[0] == "clarify"
    assert steps("the towel, give me, I clean with it")[1] == [("pick", "towel", {}),
                                                             ("pass", None, {})]


def test_a_step_with_its_own_direction_takes_no_amount_from_the_one_before() -> None:
    assert steps("push the bottle to the left a bit and then the blue cup towards me")[1] == [
        ("push", "bottle", {"direction": "left", "distance_m": 0.05}),
        ("push", "cup_blue", {"direction": "toward_user"})]


def test_an_amount_of_no_step_is_asked_about() -> None:
    seq = fuse(words("give the blue cup about a third"), [], SCENE.objects, holding="bottle")
    assert seq.status is FusionStatus.CLARIFY


def test_odd_amounts_and_what_we_do_ourselves() -> None:
    assert steps("shove the red cup a tiddly bit to the left")[1] == [
        ("push", "cup_red", {"direction": "left", "distance_m": 0.05})]
    assert steps("push the plate small, let it come towards me")[1] == [
        ("push", "plate", {"direction": "toward_user", "distance_m": 0.05})]
    seq = fuse(words("tip it out into the bin, we'll wash the cup after"), [], SCENE.objects,
               holding="cup_red")
    assert [s.action for s in seq.subcommands] == ["flush"]
    assert steps("clear the rubbish off the table, please")[1] == [("pick", "rubbish", {}),
                                                                   ("throw", None, {})]


def test_un_po_is_a_little_and_i_need_to_clean_is_mine() -> None:
    seq = fuse(words("pour in the green bowl un po', not too much"), [], SCENE.objects,
               holding="bottle")
    assert [(s.action, dict(s.metrics)) for s in seq.subcommands] == [
        ("pour", {"angle_deg": 30.0})]
    assert steps("push the bottle away, far, I need to clean here")[1] == [
        ("push", "bottle", {"direction": "away", "distance_m": 0.2})]


def test_convey_takes_it_where_it_is_said_to_go() -> None:
    assert steps("kindly convey the refuse to the dustbin")[1] == [("pick", "rubbish", {}),
                                                                  ("throw", None, {})]
    assert steps("convey the red cup to me, if you would")[1] == [("pick", "cup_red", {}),
                                                                 ("pass", None, {})]
    assert steps("limpar the plate, bem")[1] == [("clean", "plate", {})]
