"""The page's state (ui/view.py) and its plain words (ui/words.py), without a browser."""

from __future__ import annotations

import pytest

from nmm_hri.messages import SceneObject, SceneState
from nmm_hri.ui.view import PHASES, PageView, step_status, technical
from nmm_hri.ui.words import plain, sentence, short_name

CUP_RED = SceneObject("cup_red", "cup", "red", (0.45, 0.10, 0.05), 0.10, 0.07)
BOWL = SceneObject("bowl_green", "bowl", "green", (0.45, -0.15, 0.05), 0.08, 0.15)
PLATE = SceneObject("plate", "plate", "white", (0.35, 0.25, 0.01), 0.02, 0.2, True)
SCENE = SceneState((CUP_RED, BOWL, PLATE))


def test_plain_words_name_objects_and_say_tap_instead_of_point() -> None:
    assert plain("which cup? I see cup_red and the bowl_green: point at it and say 'this'",
                 SCENE) == ("Which cup? I see the red cup and the green bowl: tap it on the "
                            "camera view or press its button")
    assert plain("put it on the white plate", SCENE) == "Put it on the white plate"
    assert short_name("cup_red", SCENE) == "red cup"
    assert sentence(["pick up the red cup", "pour it into the green bowl"]) == \
        "I will pick up the red cup and pour it into the green bowl."


def test_a_new_command_keeps_nothing_of_the_last_one() -> None:
    view = PageView()
    view.heard, view.understood = "pick this", "I will pick up the red cup."
    view.steps = [{"text": "pick up the red cup", "status": "done"}]
    view.question = {"text": "Which cup?", "choices": []}
    view.enter("done", "Done.")
    before = view.command
    view.new_command()
    out = view.to_json()
    assert out["command"] == before + 1
    assert (out["heard"], out["understood"], out["question"], out["steps"], out["tech"]) == \
        ("", "", None, [], {})
    assert out["phase"] == "done"  # the phase changes with enter(), never by itself
    with pytest.raises(ValueError):
        view.enter("running", "not a page phase")
    assert set(PHASES) >= {"idle", "listening", "heard", "question", "confirm", "moving",
                           "done", "stopped", "refused"}


def test_steps_and_the_technical_view() -> None:
    assert [step_status(i, 1) for i in range(3)] == ["done", "running", "pending"]
    tech = technical({"sequence": [{"action": "pick", "object": "cup_red", "class": "cup",
                                    "colour": None, "pronoun": "this", "pronoun_t": 27.4,
                                    "metric": {}, "candidates": [
                                        {"object": "cup_red", "distance_m": 0.012}]}],
                      "verdict": "ok", "program": [{"skill": "pick", "object": "cup_red"}],
                      "reason": "", "planner": "rules"},
                     [{"text": "this", "t_start": 27.4, "pronoun": True, "object": "cup_red"}],
                     ["pick up the red cup"])
    assert tech["sequence"][0].startswith("C1: pick cup_red  ['this' at 27.40 s]")
    assert "cup_red (d = 0.012 m)" in tech["sequence"][0]
    assert tech["sequence"][-1] == "omega (complete)"
    assert tech["transcript"] == ["this @27.40s -> cup_red"]
    assert tech["program"] == ["pick(object=cup_red)  = pick up the red cup"]
