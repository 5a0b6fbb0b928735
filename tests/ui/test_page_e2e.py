"""End-to-end: the page in headless Chromium against `python -m nmm_hri.ui` (simulated scene).

One server for the module (twice real time); the tests run in file order and share its
world: the last one leaves the arm stopped mid-motion.
"""

from __future__ import annotations

import time
from typing import Any

PageWatch = Any  # conftest.PageWatch
Served = Any  # conftest.Served


def _fps(ui: PageWatch, seconds: float) -> float:
    f0 = ui.page.evaluate("nmm.frames")
    time.sleep(seconds)
    return (ui.page.evaluate("nmm.frames") - f0) / seconds


def test_page_loads_without_console_errors_or_external_requests(ui: PageWatch) -> None:
    page = ui.page
    page.wait_for_function("nmm.info && nmm.info.objects.length > 0", timeout=10000)
    assert page.title().startswith("NMM-HRI")
    assert page.is_visible("#stop") and page.is_visible("#camera") and page.is_visible("#view3d")
    assert page.evaluate("nmm.header.overlay.objects.length") >= 5
    speech = page.inner_text("#speech")
    assert speech.startswith(("Speech recognition:", "Speech recognition is not installed"))
    time.sleep(1.0)
    ui.screenshot("live_view")
    assert ui.errors == []
    assert ui.external_requests() == []
    assert any(u.endswith("/static/app.js") for u in ui.requests)


def test_live_frames_at_least_10_per_second_while_the_person_points(ui: PageWatch) -> None:
    page = ui.page
    page.select_option("#example", "pick_cup")
    page.click("#act")
    ui.wait_state("acting")
    page.wait_for_function("nmm.header && nmm.header.overlay.pointed === 'cup_red'",
                           timeout=20000)
    ui.screenshot("pointing_highlight")
    fps = _fps(ui, 1.5)  # the arm moves and holds: frames are rendered afresh
    print(f"frames/s while pointing: {fps:.1f}")
    assert fps >= 10.0, f"only {fps:.1f} frames/s"
    state = ui.wait_state("confirm", "clarify", "idle", timeout_s=30)
    assert state == "confirm", page.inner_text("#status")
    transcript = page.inner_text("#transcript")
    assert "this" in transcript and "cup_red" in transcript  # the pronoun's moment, marked
    page.click("#cancel")
    ui.wait_state("idle")
    assert ui.errors == []


def test_ambiguous_command_shows_the_question_and_a_word_answers_it(ui: PageWatch) -> None:
    page = ui.page
    page.fill("#text", "pick the cup")
    page.press("#text", "Enter")
    ui.wait_state("clarify")
    assert page.is_visible("#questionpanel")
    question = page.inner_text("#question")
    assert "which cup" in question.lower()
    buttons = page.inner_text("#candidates")
    assert "cup_red" in buttons and "cup_blue" in buttons
    page.wait_for_function("nmm.header.candidates.length === 2", timeout=5000)
    ui.screenshot("question")
    page.fill("#text", "the blue one")
    page.press("#text", "Enter")
    ui.wait_state("confirm")
    assert "blue cup" in page.inner_text("#program")
    page.click("#cancel")
    ui.wait_state("idle")
    assert ui.errors == []


def test_tap_cup_and_plate_then_text_runs_the_program(ui: PageWatch, served: Served) -> None:
    page = ui.page
    ui.tap("cup_red")
    ui.wait_state("listening")
    ui.tap("plate")
    page.wait_for_function("nmm.header.selected.length === 2", timeout=5000)
    page.fill("#text", "pick this and put it there")
    page.press("#text", "Enter")
    ui.wait_state("confirm")
    program = page.inner_text("#program")
    assert "pick up the red cup" in program and "plate" in program
    assert "safe to run" in page.inner_text("#verdict")
    ui.screenshot("confirm")
    results = ui.event_count("result_view")
    steps = ui.event_count("step")
    page.click("#confirm")
    ui.wait_state("running")
    frames0, t0 = page.evaluate("nmm.frames"), time.monotonic()
    ui.wait_event("step", after=steps + 1, timeout_s=90)  # the second step has started
    page.wait_for_function("document.querySelectorAll('#progress li.done').length >= 1")
    ui.screenshot("running")
    result = ui.wait_event("result_view", after=results, timeout_s=120)
    motion_fps = (page.evaluate("nmm.frames") - frames0) / (time.monotonic() - t0)
    print(f"frames/s during the motion: {motion_fps:.1f}")
    assert result["status"] == "succeeded", result
    assert [s["ok"] for s in result["steps"]] == [True, True]
    ui.wait_state("idle")
    assert page.locator("#progress li.done").count() == 2
    assert page.inner_text("#outcome").startswith("Done")
    objects = {o["id"]: o for o in page.evaluate("nmm.header.scene3d.objects")}
    cup, plate = objects["cup_red"]["p"], objects["plate"]["p"]
    assert abs(cup[0] - plate[0]) < 0.06 and abs(cup[1] - plate[1]) < 0.06  # on the plate
    ui.screenshot("done")
    assert ui.errors == []


def test_microphone_streams_audio_to_the_speech_stage(ui: PageWatch, served: Served) -> None:
    page = ui.page
    speech = served.get("/api/info")["speech"]
    if not speech["available"]:  # the page must say so, and typing must still work
        assert "not installed" in page.inner_text("#micstatus")
        assert page.is_disabled("#mic")
        return
    n0 = speech["samples_received"]
    page.hover("#mic")
    page.mouse.down()
    ui.wait_state("listening", timeout_s=10)
    time.sleep(1.5)
    page.mouse.up()
    assert page.evaluate("nmm.audioChunks || 0") >= 5
    ui.wait_state("idle", "clarify", "confirm", timeout_s=90)  # the ASR answered
    received = served.get("/api/info")["speech"]["samples_received"] - n0
    assert received >= 16000, f"only {received} samples reached the server"
    if page.evaluate("nmm.state") != "idle":
        page.click("#cancel")
        ui.wait_state("idle")
    assert ui.errors == []


def test_stop_during_a_motion_halts_the_arm_within_200_ms(ui: PageWatch, served: Served
                                                          ) -> None:
    page = ui.page
    ui.tap("cup_red")
    ui.wait_state("listening")
    page.fill("#text", "pick this")
    page.press("#text", "Enter")
    ui.wait_state("confirm")
    steps = ui.event_count("step")
    reports = ui.event_count("stop_report")
    page.click("#confirm")
    ui.wait_event("step", after=steps, timeout_s=30)
    time.sleep(0.5)
    page.wait_for_function("nmm.header.arm_speed > 0.2", timeout=30000)  # mid-motion
    assert page.evaluate("nmm.state") == "running"
    tcp0 = page.evaluate("nmm.header.scene3d.tcp")
    page.click("#stop")
    report = ui.wait_event("stop_report", after=reports, timeout_s=30)
    ui.wait_state("idle")
    print(f"stop: {report}")
    assert report["joint_speed_at_stop_rad_s"] > 0.05, f"the arm was not moving: {report}"
    assert report["latency_ms"] <= 200.0, report
    assert "Stopped" in page.inner_text("#outcome")
    time.sleep(1.0)
    tcp1 = page.evaluate("nmm.header.scene3d.tcp")
    assert max(abs(a - b) for a, b in zip(tcp0, tcp1, strict=True)) < 0.1  # it did not go on
    ui.screenshot("stopped")
    assert served.get("/api/stats")["stop_latencies_ms"]
    assert ui.errors == []
