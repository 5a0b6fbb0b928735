"""The world thread without a browser: requests in, events out, STOP timing (no server)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("PIL")

from nmm_hri.ui.hub import Hub  # noqa: E402
from nmm_hri.ui.world_thread import UiConfig, WorldThread  # noqa: E402


def _events(hub: Hub, kind: str) -> list[dict[str, Any]]:
    return [m["payload"] for m in hub.snapshot()[1] if m.get("kind") == kind]


def _wait(pred: Any, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.02)


SAID: list[str] = []  # what the robot said (the spoken-feedback hook)


@pytest.fixture(scope="module")
def world() -> Iterator[tuple[WorldThread, Hub]]:
    hub = Hub(history=2000)
    wt = WorldThread(UiConfig(time_scale=4.0, fps=8.0, image_width=320), hub, say=SAID.append)
    wt.start()
    assert wt.ready.wait(90) and wt.error is None, wt.error
    yield wt, hub
    wt.shutdown()
    wt.join(10)


def test_frames_are_published_with_an_overlay(world: tuple[WorldThread, Hub]) -> None:
    wt, hub = world
    n0 = hub.frames_published
    _wait(lambda: hub.frames_published >= n0 + 3, 20)
    assert hub.latest_frame is not None and hub.latest_frame[:2] == b"\xff\xd8"  # a JPEG
    stats = wt.frames.stats
    assert stats.rendered >= 1 and stats.published >= 3


def test_ambiguous_then_tap_answers(world: tuple[WorldThread, Hub]) -> None:
    wt, hub = world
    wt.submit("text", text="pick the cup")
    _wait(lambda: hub.snapshot()[0].get("state") == "clarify", 20)
    q = hub.snapshot()[0]["question"]
    assert {c["id"] for c in q["candidates"]} == {"cup_red", "cup_blue"}
    assert SAID[-1] == "Which cup, the red cup or the blue cup?", SAID  # said, not only shown
    assert _events(hub, "robot_says")[-1]["text"] == SAID[-1]
    wt.submit("tap", object_id="cup_red")
    _wait(lambda: hub.snapshot()[0].get("state") == "confirm", 20)
    assert SAID[-1] == "I will pick up the red cup. Shall I go ahead?", SAID
    view = _events(hub, "outcome_view")[-1]
    assert view["program"][0] == {"skill": "pick", "object": "cup_red", "speed": "normal"} \
        or view["program"][0]["object"] == "cup_red"
    wt.submit("text", text="no")
    _wait(lambda: wt.state == "idle", 20)


def test_stop_during_motion_halts_within_200_ms_of_simulated_time(
        world: tuple[WorldThread, Hub]) -> None:
    wt, hub = world
    wt.submit("tap", object_id="cup_blue")
    wt.submit("text", text="pick this")
    _wait(lambda: wt.state == "confirm", 20)
    wt.submit("text", text="yes")  # the spoken/typed confirmation
    _wait(lambda: wt.state == "running", 20)
    _wait(lambda: len(_events(hub, "step")) > 0, 30)
    time.sleep(0.3)
    n = len(_events(hub, "stop_report"))
    wt.stop_now("test")
    _wait(lambda: len(_events(hub, "stop_report")) > n, 30)
    report = _events(hub, "stop_report")[-1]
    print(report)
    assert report["joint_speed_at_stop_rad_s"] > 0.05
    assert report["latency_ms"] <= 200.0
    _wait(lambda: wt.state == "idle", 20)
    result = _events(hub, "result_view")[-1]
    assert result["status"] == "stopped"
    assert SAID[-1].startswith("I stopped"), SAID


def test_an_unsure_word_is_read_back_even_when_programs_run_unasked() -> None:
    hub = Hub(history=2000)
    said: list[str] = []
    wt = WorldThread(UiConfig(time_scale=4.0, fps=4.0, image_width=320, confirm=False), hub,
                     say=said.append)
    wt.start()
    try:
        assert wt.ready.wait(90) and wt.error is None, wt.error
        # "red" heard at a confidence below the read-back threshold
        wt.submit("heard", words=[("pick", 0.0, 0.3, 0.95), ("the", 0.35, 0.45, 0.95),
                                  ("red", 0.5, 0.7, 0.4), ("cup", 0.75, 0.95, 0.95),
                                  ("finish", 1.0, 1.3, 0.95)])
        _wait(lambda: hub.snapshot()[0].get("state") == "confirm", 30)
        assert any("Did you say 'red'?" in s for s in said), said
        view = _events(hub, "outcome_view")[-1]
        assert view["read_back"] == "Did you say 'red'?"
    finally:
        wt.shutdown()
        wt.join(10)


def _view(hub: Hub) -> dict[str, Any]:
    return dict(hub.snapshot()[0].get("view") or {})


def test_the_page_state_goes_question_confirm_moving_stopped(
        world: tuple[WorldThread, Hub]) -> None:
    """One current state for the page: each phase carries only its own command's words."""
    wt, hub = world
    wt.submit("text", text="pick the cup")
    _wait(lambda: _view(hub).get("phase") == "question", 20)
    v = _view(hub)
    assert [c["name"] for c in v["question"]["choices"]] == ["red cup", "blue cup"] or \
        sorted(c["name"] for c in v["question"]["choices"]) == ["blue cup", "red cup"]
    assert v["heard"] == "pick the cup" and v["steps"] == [] and v["understood"] == ""
    wt.submit("tap", object_id="cup_red")
    _wait(lambda: _view(hub).get("phase") == "confirm", 20)
    v = _view(hub)
    assert v["understood"] == "I will pick up the red cup." and v["question"] is None
    assert [s["status"] for s in v["steps"]] == ["pending"]
    wt.submit("confirm")
    _wait(lambda: _view(hub).get("phase") == "moving" and _view(hub)["step"] == 1, 30)
    assert _view(hub)["steps"][0]["status"] == "running"
    assert _view(hub)["headline"].startswith("Step 1 of 1: pick up the red cup.")
    time.sleep(0.3)
    wt.stop_now("test")
    _wait(lambda: _view(hub).get("phase") == "stopped" and wt.state == "idle", 30)
    time.sleep(0.3)  # the queued stop request is handled: the halted command's view stays
    v = _view(hub)
    assert v["phase"] == "stopped" and v["understood"] == "I will pick up the red cup."
    assert v["steps"][0]["status"] in ("not done", "failed")
    command = v["command"]
    wt.submit("text", text="pick the cup")  # a new command: nothing of the last one
    _wait(lambda: _view(hub).get("phase") in ("question", "confirm", "refused"), 20)
    v = _view(hub)
    assert v["command"] == command + 1
    assert all(s["status"] == "pending" for s in v["steps"]), v["steps"]
    wt.submit("cancel")
    _wait(lambda: wt.state == "idle", 20)


def test_the_carer_can_have_only_risky_motions_asked_about(
        world: tuple[WorldThread, Hub]) -> None:
    wt, hub = world
    _wait(lambda: wt.state == "idle", 20)
    wt.submit("confirm_mode", mode="risky")
    _wait(lambda: wt.confirm_mode == "risky", 10)
    wt.submit("text", text="pick the red cup and pour it into the green bowl")
    _wait(lambda: _view(hub).get("phase") in ("confirm", "question", "refused"), 30)
    assert _view(hub)["phase"] == "confirm", _view(hub)["headline"]  # a pour: asked
    wt.submit("cancel")
    _wait(lambda: wt.state == "idle", 20)
    results = len(_events(hub, "result_view"))
    wt.submit("text", text="home")  # no risk: it runs without a question
    _wait(lambda: len(_events(hub, "result_view")) > results, 60)
    assert _events(hub, "result_view")[-1]["status"] == "succeeded"
    _wait(lambda: wt.state == "idle", 20)
    wt.submit("confirm_mode", mode="always")
    wt.submit("text", text="home")
    _wait(lambda: _view(hub).get("phase") == "confirm", 30)  # asked again
    wt.submit("cancel")
    _wait(lambda: wt.state == "idle", 20)
    wt.submit("confirm_mode", mode="sometimes")  # not a mode: said, and nothing changes
    _wait(lambda: "unknown confirm mode" in _view(hub).get("notice", "").lower(), 10)
    assert wt.confirm_mode == "always"


def test_the_carer_sets_the_arm_that_points(world: tuple[WorldThread, Hub]) -> None:
    wt, hub = world
    _wait(lambda: wt.state == "idle", 20)
    assert wt.system.fusion_config.arm == "right"
    wt.submit("pointing_arm", arm="left")
    _wait(lambda: wt.info.get("pointing_arm") == "left", 10)
    assert wt.system.fusion_config.arm == "left"
    wt.submit("pointing_arm", arm="both hands")  # not a choice: said, and nothing changes
    _wait(lambda: "unknown pointing arm" in _view(hub).get("notice", "").lower(), 10)
    assert wt.system.fusion_config.arm == "left"
    wt.submit("pointing_arm", arm="right")
    _wait(lambda: wt.system.fusion_config.arm == "right", 10)



def test_words_that_call_a_command_off() -> None:
    from nmm_hri.ui.world_thread import calls_off

    for text in ("no", "ah, no need", "never mind", "forget it", "wait!", "cancel that"):
        assert calls_off(text), text
    for text in ("put it on the plate", "the blue one is nice", "yes", "slower"):
        assert not calls_off(text), text


def test_a_cancel_said_while_the_arm_moves_stops_it(world: tuple[WorldThread, Hub]) -> None:
    """"Bottle. Give me. ... Ah, no. No need.": heard while the motion runs, it stops it (a
    cancel is a stop once the arm moves); other words do not."""
    wt, hub = world
    wt.submit("tap", object_id="cup_red")
    wt.submit("text", text="pick this")
    _wait(lambda: wt.state == "confirm", 20)
    wt.submit("text", text="yes")
    _wait(lambda: wt.state == "running", 20)
    _wait(lambda: len(_events(hub, "step")) > 0, 30)
    stops = len(_events(hub, "stop_report"))
    # as the server does with each typed text or recognised utterance
    assert not wt.stop_if_called_off("the blue one is nice")  # no cancel: the arm goes on
    time.sleep(0.5)
    assert wt.state == "running" and len(_events(hub, "stop_report")) == stops
    assert wt.stop_if_called_off("ah, no need, forget it")
    _wait(lambda: len(_events(hub, "stop_report")) > stops, 30)
    _wait(lambda: wt.state == "idle", 20)
    assert _events(hub, "result_view")[-1]["status"] == "stopped"
