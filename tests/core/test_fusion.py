import numpy as np
import pytest

from nmm_hri.bench.core import bench_clutter, clutter_trial
from nmm_hri.fusion import CommandFuser, FusionConfig, fuse, point_to_ray_distance
from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.fusion.fuser import close_after_speech
from nmm_hri.messages import FusionStatus, PointingRay, SceneObject, Skeleton, Word
from nmm_hri.session.synth import default_scene
from nmm_hri.vocabulary import parse_number

SCENE = default_scene()


def words(text: str, t0: float = 0.0, step: float = 0.4) -> list[Word]:
    return [Word(w, t0 + i * step, t0 + i * step + 0.3) for i, w in enumerate(text.split())]


def rays_at(target: str, t0: float, t1: float, origin=(1.0, -0.2, 0.4)) -> list[PointingRay]:
    obj = SCENE.get(target)
    assert obj is not None
    d = np.asarray(obj.position) - np.asarray(origin)
    return [PointingRay(t, origin, tuple(d)) for t in np.arange(t0, t1, 1 / 30)]


def test_eq1_point_to_line_distance() -> None:
    ray = PointingRay(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert point_to_ray_distance(ray, (2.0, 0.3, 0.4)) == pytest.approx(0.5)
    # behind the hand: distance to the origin, not to the line
    assert point_to_ray_distance(ray, (-2.0, 0.0, 0.0)) == pytest.approx(2.0)


@pytest.mark.parametrize("tokens,value", [
    (["ninety"], 90), (["forty", "five"], 45), (["a", "hundred", "and", "twenty"], 120),
    (["45"], 45), (["two", "hundred", "and", "seventy"], 270), (["cup"], None),
    (["one", "thousand"], 1000), (["two", "thousand", "and", "five"], 2005),
])
def test_number_words(tokens: list[str], value: float | None) -> None:
    assert parse_number(tokens) == value


def test_pronoun_uses_the_ray_at_the_moment_it_is_spoken() -> None:
    # the arm points at the red cup while "this" is said, and at the blue cup later
    ws = words("pick this cup finish")
    rays = rays_at("cup_red", 0.0, 1.0) + rays_at("cup_blue", 1.2, 2.5)
    seq = fuse(ws, rays, SCENE.objects)
    assert seq.status is FusionStatus.COMPLETE
    assert seq.subcommands[0].object_id == "cup_red"
    ws_late = words("pick this cup finish", t0=1.2)
    assert fuse(ws_late, rays, SCENE.objects).subcommands[0].object_id == "cup_blue"


def test_class_word_restricts_candidates() -> None:
    # pointing at the plate but saying "cup": the nearest cup within reach of the ray wins,
    # or fusion asks; never the plate
    seq = fuse(words("pick this cup finish"), rays_at("plate", 0.0, 2.0), SCENE.objects)
    assert seq.subcommands[0].object_id != "plate"


def test_two_pronouns_in_a_target_action_split_off_a_pick() -> None:
    ws = words("pour this cup into that bowl finish")
    rays = rays_at("cup_red", 0.0, 1.3) + rays_at("bowl_green", 1.45, 3.0)
    seq = fuse(ws, rays, SCENE.objects)
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "cup_red"), ("pour", "bowl_green")]


def test_metrics_are_parsed() -> None:
    ws = words("pick this cup pour into that bowl forty five degrees slowly finish")
    rays = rays_at("cup_red", 0.0, 1.3) + rays_at("bowl_green", 1.5, 3.5)
    seq = fuse(ws, rays, SCENE.objects)
    pour = seq.subcommands[1]
    assert pour.metric("angle_deg") == 45 and pour.metric("speed") == "slow"


def test_cancel_discards_and_words_after_finish_are_kept_but_ignored() -> None:
    seq = fuse(words("pick this cup cancel"), rays_at("cup_red", 0, 2), SCENE.objects)
    assert seq.status is FusionStatus.CANCELLED and seq.subcommands == ()
    seq = fuse(words("home finish pick"), [], SCENE.objects)
    assert [s.action for s in seq.subcommands] == ["home"]
    assert [w.text for w in seq.transcript] == ["home", "finish", "pick"]
    assert "pick" in seq.ignored_words


def test_pause_closes_a_complete_intention() -> None:
    fuser = CommandFuser(SCENE.objects)
    for w in words("home"):
        fuser.add_word(w)
    assert fuser.poll(0.5) is None
    closed = fuser.poll(2.5)
    assert closed is not None and closed.closed_by == "pause"


def _heard(text: str) -> CommandFuser:
    fuser = CommandFuser(SCENE.objects)
    for w in words(text):
        fuser.add_word(w)
    return fuser


@pytest.mark.parametrize("text", [
    "home", "throw it away", "push the plate near", "push the plate left",
    "pick the red cup and put it in the green bowl",
    "pick the red cup and pour it into the green bowl ninety degrees",
])
def test_a_complete_terminal_command_closes_after_the_short_pause(text: str) -> None:
    fuser = _heard(text)
    cfg = fuser.config
    assert cfg.short_pause_s < cfg.pause_s
    last = fuser.last_word_t
    assert last is not None
    assert fuser.pause_needed() == cfg.short_pause_s
    assert fuser.poll(last + cfg.short_pause_s - 0.05) is None
    closed = fuser.poll(last + cfg.short_pause_s + 0.01)
    assert closed is not None and closed.closed_by == "pause"
    assert closed.status is FusionStatus.COMPLETE


@pytest.mark.parametrize("text", [
    "pick the red cup",  # a pick usually continues
    "pick the red cup and pour it into the green bowl",  # the angle may follow
    "push the plate",  # no direction yet
    "home and",  # a trailing connector
    "pick the red cup and pour it into the green bowl ninety",  # the unit may follow
    "pick the red cup and pour it into the green bowl at 60",  # (as the recogniser writes it)
])
def test_a_command_that_may_continue_waits_for_the_long_pause(text: str) -> None:
    fuser = _heard(text)
    cfg = fuser.config
    last = fuser.last_word_t
    assert last is not None
    assert fuser.pause_needed() == cfg.pause_s
    assert fuser.poll(last + cfg.short_pause_s + 0.2) is None
    closed = fuser.poll(last + cfg.pause_s + 0.01)
    assert closed is not None and closed.closed_by == "pause"


def test_the_pause_keeps_a_trailing_number() -> None:
    fuser = _heard("pick the red cup and pour it into the green bowl ninety")
    closed = fuser.poll(100.0)
    assert closed is not None
    assert dict(closed.subcommands[-1].metrics)["angle_deg"] == 90


def test_a_fragment_after_a_short_pause_still_attaches() -> None:
    # "pick the red cup" ... 0.6 s ... "and put it in the green bowl": the pick waits
    fuser = CommandFuser(SCENE.objects)
    ws = words("pick the red cup") + words("and put it in the green bowl", t0=2.2)
    for w in ws:
        assert fuser.poll(w.t_start) is None
        fuser.add_word(w)
    seq = fuser.finish()
    assert [s.action for s in seq.subcommands] == ["pick", "put"]


def test_close_after_speech_polls_on_a_tick_and_a_long_pause_is_configurable() -> None:
    fuser = CommandFuser(SCENE.objects, config=FusionConfig(pause_s=2.0, short_pause_s=0.3))
    for w in words("home"):
        fuser.add_word(w)
    t = close_after_speech(fuser, 0.02)
    assert t is not None and 0.3 <= t - 0.3 < 0.3 + 0.021
    fuser = CommandFuser(SCENE.objects, config=FusionConfig(pause_s=2.0, short_pause_s=0.3))
    for w in words("pick the red cup"):
        fuser.add_word(w)
    t = close_after_speech(fuser, 0.05)
    assert t is not None and 2.0 <= t - fuser.last_word_t < 2.051  # type: ignore[operator]
    with pytest.raises(ValueError, match="tick_s"):
        close_after_speech(fuser, 0.0)
    unresolved = CommandFuser(SCENE.objects)
    for w in words("pick this cup"):  # "this" but no pointing: never complete
        unresolved.add_word(w)
    assert close_after_speech(unresolved, 0.05) is None


def test_ambiguity_is_a_result_with_candidates() -> None:
    a = SceneObject("cup_a", "cup", "red", (0.3, -0.02, 0.05), 0.09, 0.07)
    b = SceneObject("cup_b", "cup", "blue", (0.3, 0.02, 0.05), 0.09, 0.07)
    rng = np.random.default_rng(0)
    rays = [PointingRay(t, (1.0, 0.0, 0.4), (-0.7 + rng.normal(0, .02), rng.normal(0, .03),
                                             -0.35)) for t in np.arange(0, 2, 1 / 30)]
    result = resolve_deictic(rays, [a, b], max_distance_m=0.2)
    assert result.object_id is None
    assert {c.object_id for c in result.candidates} == {"cup_a", "cup_b"}
    assert "between" in result.reason


def test_skeleton_gives_the_forearm_ray() -> None:
    obj = SCENE.get("cup_blue")
    assert obj is not None
    elbow = np.array([1.0, -0.2, 0.4])
    wrist = elbow + 0.25 * (np.asarray(obj.position) - elbow) / np.linalg.norm(
        np.asarray(obj.position) - elbow)
    fuser = CommandFuser(SCENE.objects)
    for t in np.arange(0.0, 2.0, 1 / 30):
        fuser.add_skeleton(Skeleton(float(t), {"right_elbow": tuple(elbow),
                                               "right_wrist": tuple(wrist)}))
    for w in words("pick this cup finish"):
        fuser.add_word(w)
    assert fuser.finish().subcommands[0].object_id == "cup_blue"


def test_the_pointing_arm_is_a_setting_left_right_or_the_raised_one() -> None:
    def toward(name: str, elbow: np.ndarray) -> tuple[float, ...]:
        obj = SCENE.get(name)
        assert obj is not None
        d = np.asarray(obj.position) - elbow
        return tuple(elbow + 0.25 * d / np.linalg.norm(d))

    right_elbow, left_elbow = np.array([1.0, -0.2, 0.4]), np.array([1.0, 0.2, 0.5])
    # the right arm points at the blue cup, the (raised) left arm at the red cup
    joints = {"right_elbow": tuple(right_elbow), "right_wrist": toward("cup_blue", right_elbow),
              "left_elbow": tuple(left_elbow), "left_wrist": toward("cup_red", left_elbow)}
    chosen = {}
    for arm in ("right", "left", "either"):
        fuser = CommandFuser(SCENE.objects, config=FusionConfig(arm=arm))
        for t in np.arange(0.0, 2.0, 1 / 30):
            fuser.add_skeleton(Skeleton(float(t), joints))
        for w in words("pick this cup finish"):
            fuser.add_word(w)
        chosen[arm] = fuser.finish().subcommands[0].object_id
    assert chosen == {"right": "cup_blue", "left": "cup_red", "either": "cup_red"}


def test_clutter_six_cups_from_two_metres() -> None:
    """The benchmark runs 1,000 trials (>= 99% is the goal); the test runs 150."""
    result = bench_clutter(150, seed=1000)
    assert result["accuracy"] >= 0.97
    assert result["wrong_object"] <= 0.01


def test_clutter_trial_is_reproducible_from_its_seed() -> None:
    assert clutter_trial(7) == clutter_trial(7)


def test_taps_are_deictic_selections_matched_to_pronouns_in_order() -> None:
    fuser = CommandFuser(SCENE.objects)
    fuser.add_selection("cup_red", 0.5)
    fuser.add_selection("plate", 1.0)
    for w in words("pick this and put it there finish", t0=2.0):
        fuser.add_word(w)
    seq = fuser.finish()
    assert seq.status is FusionStatus.COMPLETE
    assert [(s.action, s.object_id) for s in seq.subcommands] == [
        ("pick", "cup_red"), ("put", "plate")]


def test_a_tap_that_contradicts_the_spoken_class_asks() -> None:
    fuser = CommandFuser(SCENE.objects)
    fuser.add_selection("plate", 0.5)
    for w in words("pick this cup finish", t0=1.0):
        fuser.add_word(w)
    seq = fuser.finish()
    assert seq.status is FusionStatus.CLARIFY and "tapped the plate" in seq.reason


def test_words_that_contradict_the_pointing_ask_instead_of_guessing() -> None:
    # pointing squarely at the bottle while the ASR heard "bowl"
    seq = fuse(words("pick this bowl finish"), rays_at("bottle", 0.0, 2.0), SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY
    assert "pointed at the green bottle" in seq.reason


ALIKE = [SceneObject(f"cup_{i}", "cup", "white", (0.3, y, 0.045), 0.09, 0.07, True)
         for i, y in enumerate((0.3, -0.3, 0.1, -0.1))]  # listed out of order on purpose
BOWL = SceneObject("bowl", "bowl", "green", (0.2, 0.0, 0.03), 0.055, 0.14, True)


@pytest.mark.parametrize(("text", "expect"), [
    ("pick the leftmost cup finish", ["cup_1"]),  # the user's left is -y
    ("pick the rightmost cup finish", ["cup_0"]),
    ("pick the second cup from the left finish", ["cup_3"]),
    ("pick the second cup from the right finish", ["cup_2"]),
    ("pick the third white cup from the left and put it in the bowl finish",
     ["cup_2", "bowl"]),
])
def test_an_ordinal_picks_one_of_alike_objects(text: str, expect: list[str]) -> None:
    seq = fuse(words(text), [], [*ALIKE, BOWL])
    assert seq.status is FusionStatus.COMPLETE, seq.reason
    assert [s.object_id for s in seq.subcommands] == expect
    assert all(s.metric("direction") is None for s in seq.subcommands)  # not "push left"


@pytest.mark.parametrize(("text", "reason"), [
    ("pick the middle cup finish", "no middle one of 4"),
    ("pick the fifth cup from the left finish", "I see only 4"),
    ("pick the cup finish", "which cup?"),
])
def test_an_ordinal_that_does_not_single_one_out_asks(text: str, reason: str) -> None:
    seq = fuse(words(text), [], [*ALIKE, BOWL])
    assert seq.status is FusionStatus.CLARIFY and reason in seq.reason


def test_push_left_is_still_a_direction() -> None:
    seq = fuse(words("push the leftmost cup left finish"), [], [*ALIKE, BOWL])
    assert [s.object_id for s in seq.subcommands] == ["cup_1"]
    assert seq.subcommands[0].metric("direction") == "left"


def test_one_ray_constructor_for_every_arm() -> None:
    from nmm_hri.messages import MIN_FOREARM_M, PointingRay

    ray = PointingRay.from_forearm(1.0, (1.0, 0.0, 0.4), (0.8, 0.0, 0.4), arm="left")
    assert ray is not None and ray.arm == "left"
    assert ray.direction == pytest.approx((-1.0, 0.0, 0.0))
    # seen end on, or from invalid depth: no direction, never a ray
    short = (1.0 - 0.5 * MIN_FOREARM_M, 0.0, 0.4)
    assert PointingRay.from_forearm(1.0, (1.0, 0.0, 0.4), short) is None
    assert PointingRay.from_forearm(1.0, (1.0, 0.0, float("nan")), (0.8, 0.0, 0.4)) is None
    fuser = CommandFuser(SCENE.objects)
    fuser.add_skeleton(Skeleton(0.0, {"right_elbow": (1.0, 0.0, 0.4), "right_wrist": short}))
    assert not fuser._rays  # the fuser takes its rays from the same constructor
