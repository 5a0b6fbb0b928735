"""Pure parts of the UI: answering a question, plain words, projecting boxes onto the image."""

from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.fusion import fuse
from nmm_hri.messages import FusionStatus, PointingRay, SceneObject, SceneState, Word
from nmm_hri.ui.dialogue import answer_object, is_no, is_yes, question_for, resolve_with
from nmm_hri.ui.overlay import object_at, pointed_object
from nmm_hri.ui.words import describe_step, verdict_words

CUP_RED = SceneObject("cup_red", "cup", "red", (0.45, 0.10, 0.05), 0.10, 0.07)
CUP_BLUE = SceneObject("cup_blue", "cup", "blue", (0.45, -0.15, 0.05), 0.10, 0.07)
PLATE = SceneObject("plate", "plate", "white", (0.35, 0.25, 0.01), 0.02, 0.2, True)
SCENE = SceneState((CUP_RED, CUP_BLUE, PLATE))


def _words(text: str, t0: float = 1.0) -> list[Word]:
    return [Word(tok, t0 + 0.4 * i, t0 + 0.4 * i + 0.3) for i, tok in enumerate(text.split())]


def test_a_word_answer_picks_the_candidate_it_names() -> None:
    cands = ("cup_red", "cup_blue")
    assert answer_object("the blue one", cands, SCENE) == "cup_blue"
    assert answer_object("red", cands, SCENE) == "cup_red"
    assert answer_object("cup_red", cands, SCENE) == "cup_red"
    assert answer_object("the green one", cands, SCENE) is None
    assert answer_object("hmm", cands, SCENE) is None
    assert is_yes("yes please") and not is_yes("no") and is_no("no, cancel")


def test_answering_a_class_only_command_inserts_this_and_taps() -> None:
    words = _words("pick the cup")
    seq = fuse(words, [], SCENE.objects)
    assert seq.status is FusionStatus.CLARIFY
    q = question_for(seq)
    assert q is not None and set(q.candidates) == {"cup_red", "cup_blue"}
    new_words, taps = resolve_with(words, [], seq, q.subcommand, "cup_blue")
    assert [w.text for w in new_words] == ["pick", "the", "this", "cup"]
    again = fuse(new_words, [], SCENE.objects, taps=taps)
    assert again.status is FusionStatus.COMPLETE
    assert again.subcommands[0].object_id == "cup_blue"


def test_answering_keeps_the_objects_already_chosen_for_other_pronouns() -> None:
    words = _words("pick this and put it there")
    # "this" tapped on the red cup; "there" pointed at nothing
    seq = fuse(words, [], SCENE.objects, taps=[(0.5, "cup_red")])
    assert seq.status is FusionStatus.CLARIFY
    q = question_for(seq)
    assert q is not None
    new_words, taps = resolve_with(words, [(0.5, "cup_red")], seq, q.subcommand, "plate")
    assert [obj for _, obj in taps] == ["cup_red", "plate"]
    again = fuse(new_words, [], SCENE.objects, taps=taps)
    assert again.status is FusionStatus.COMPLETE
    assert [s.object_id for s in again.subcommands] == ["cup_red", "plate"]


def test_plain_words() -> None:
    assert describe_step({"skill": "pick", "object": "cup_red"}, SCENE) == "pick up the red cup"
    assert describe_step({"skill": "place", "target": "plate"}, SCENE) == \
        "put it on the white plate"
    assert "90 degrees" in describe_step({"skill": "pour", "target": "plate",
                                          "angle_deg": 90}, SCENE)
    assert verdict_words("rejected", "no bin").startswith("I will not")


def test_pointed_object_and_box_hit_test() -> None:
    elbow = np.array([1.0, 0.1, 0.3])
    ray = PointingRay(0.0, tuple(elbow), tuple(np.array(CUP_RED.position) - elbow))
    assert pointed_object(ray, SCENE.objects)[0] == "cup_red"
    resting = PointingRay(0.0, tuple(elbow), (-0.5, -0.1, -0.85))
    assert pointed_object(resting, SCENE.objects)[0] is None
    boxes = [{"id": "big", "box": [0, 0, 100, 100]}, {"id": "small", "box": [40, 40, 60, 60]}]
    assert object_at(boxes, 50, 50) == "small"
    assert object_at(boxes, 105, 50) == "big"
    assert object_at(boxes, 300, 300) is None


def test_projected_boxes_land_on_the_rendered_objects() -> None:
    pytest.importorskip("mujoco")
    from nmm_hri.sim.world import SimWorld
    from nmm_hri.ui.overlay import Projector, overlay

    with SimWorld("default") as world:
        w, h = 320, 240
        proj = Projector(world.camera_intrinsics(), world.T_base_camera(), w, h)
        objects = [world.scene_object(o) for o in ("cup_red", "cup_blue")]
        ov = overlay(proj, objects, {}, None, None)
        rgb = world.render_camera_rgb(w, h).astype(int)
        for box in ov["objects"]:
            u0, v0, u1, v1 = (round(x) for x in box["box"])
            patch = rgb[v0:v1, u0:u1].reshape(-1, 3)
            if box["id"] == "cup_red":
                assert np.mean((patch[:, 0] > 120) & (patch[:, 0] > patch[:, 2] + 60)) > 0.2
            else:
                assert np.mean((patch[:, 2] > 120) & (patch[:, 2] > patch[:, 0] + 60)) > 0.2
