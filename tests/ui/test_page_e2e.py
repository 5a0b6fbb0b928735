"""End-to-end: the page in headless Chromium against `python -m nmm_hri.ui` (simulated scene).

One server for the module (twice real time); the tests run in file order and share its
world: the last one leaves the arm stopped mid-motion.
"""

from __future__ import annotations

import io
import json
import os
import time
import urllib.request
import wave
from typing import Any

import pytest

PageWatch = Any  # conftest.PageWatch
Served = Any  # conftest.Served
Bench = dict[str, Any]


def _fps(ui: PageWatch, seconds: float) -> float:
    f0 = ui.page.evaluate("nmm.frames")
    time.sleep(seconds)
    return (ui.page.evaluate("nmm.frames") - f0) / seconds


def test_page_loads_without_console_errors_or_external_requests(ui: PageWatch) -> None:
    page = ui.page
    page.wait_for_function("nmm.info && nmm.info.objects.length > 0", timeout=10000)
    assert page.title().startswith("NMM-HRI")
    assert page.is_visible("#stop") and page.is_visible("#camera")
    page.click("#techtoggle")  # the 3D view is in the technical view, one click away
    assert page.is_visible("#view3d")
    page.click("#techtoggle")
    assert page.evaluate("nmm.header.overlay.objects.length") >= 5
    speech = page.inner_text("#speech")
    assert speech.startswith(("Speech recognition:", "Speech recognition is not installed"))
    time.sleep(1.0)
    ui.screenshot("live_view")
    assert ui.errors == []
    assert ui.external_requests() == []
    assert any(u.endswith("/static/app.js") for u in ui.requests)


def _say_into_the_microphone(ui: PageWatch, wav: Any) -> None:
    """Hold the talk button while Chromium's fake microphone plays the WAV, then release."""
    page = ui.page
    page.hover("#mic")
    page.mouse.down()  # the fake microphone plays the WAV from the capture's start
    page.wait_for_function("document.getElementById('mic').getAttribute('aria-pressed') "
                           "=== 'true'", timeout=10000)
    time.sleep(wav.duration_s - wav.tail_s + 1.0)
    page.mouse.up()


def _stream(served: Served) -> dict[str, Any]:
    return dict(served.get("/api/stats")["stream"])


def _wav_info(data: bytes) -> tuple[int, int, float]:
    """(channels, sample rate, duration): raises if it is not a WAV."""
    with wave.open(io.BytesIO(data)) as w:
        return w.getnchannels(), w.getframerate(), w.getnframes() / w.getframerate()


def test_bad_websocket_requests_are_ignored_and_the_connection_goes_on(served: Served) -> None:
    from websockets.sync.client import connect

    with connect(served.url.replace("http", "ws") + "/ws", max_size=None) as ws:
        for bad in ("not json", "[1, 2]", '{"type": "tap", "u": "left"}',
                    '{"type": "no such thing"}', '{"type": "text", "text": 7}'):
            ws.send(bad)
        ws.send(json.dumps({"type": "text", "text": "pick the cup"}))
        deadline = time.monotonic() + 30
        state = ""
        while state != "clarify":
            assert time.monotonic() < deadline, "no answer after the bad requests"
            msg = ws.recv(30)
            if isinstance(msg, str):
                state = json.loads(msg).get("state", state)
        ws.send(json.dumps({"type": "cancel"}))
        while state != "idle":
            msg = ws.recv(30)
            if isinstance(msg, str):
                state = json.loads(msg).get("state", state)
    assert served.proc.poll() is None


def test_phone_screen_and_keyboard_only(ui: PageWatch) -> None:
    page = ui.page
    page.set_viewport_size({"width": 390, "height": 844})  # a phone, portrait
    page.wait_for_timeout(300)
    width = page.evaluate("document.documentElement.scrollWidth")
    assert width <= 391, f"the page is {width} px wide on a 390 px screen"
    stop = page.locator("#stop").bounding_box()
    cam = page.locator("#camera").bounding_box()
    assert stop["y"] + stop["height"] <= 844 and stop["x"] + stop["width"] <= 390
    assert cam["width"] >= 300  # the camera view fills the width
    ui.screenshot("phone")
    page.mouse.wheel(0, 1500)  # STOP stays on screen while scrolling
    page.wait_for_timeout(300)
    assert 0 <= page.locator("#stop").bounding_box()["y"] < 200
    page.set_viewport_size({"width": 1280, "height": 980})
    # twice the page's large default text (the browser's font size at 200%): still no
    # sideways scrolling
    page.evaluate("document.documentElement.style.fontSize = '250%'")
    page.wait_for_timeout(300)
    width = page.evaluate("document.documentElement.scrollWidth")
    # and no control sticks out of its panel (the command box did)
    sticking_out = page.evaluate("""Array.from(document.querySelectorAll('.panel')).flatMap(
        p => Array.from(p.querySelectorAll('input, button, select, canvas')).filter(
            e => e.getBoundingClientRect().right > p.getBoundingClientRect().right + 1)
        .map(e => e.id || e.tagName))""")
    page.mouse.wheel(0, -3000)
    ui.screenshot("large_text")
    page.evaluate("document.documentElement.style.fontSize = ''")
    assert width <= 1281, f"the page is {width} px wide at 200% text size"
    assert sticking_out == [], sticking_out
    # keyboard only: focus the camera, an arrow chooses an object, Enter selects it
    page.focus("#camera")
    page.keyboard.press("ArrowRight")
    assert page.inner_text("#focusname").startswith("Chosen:")
    page.keyboard.press("Enter")
    ui.wait_state("listening")
    page.wait_for_function("nmm.header.selected.length === 1", timeout=5000)
    page.keyboard.press("Escape")  # STOP from the keyboard drops the command
    ui.wait_state("idle")
    assert "Stopped" in page.inner_text("#status")
    assert ui.errors == []


def test_live_frames_arrive_while_the_person_points(ui: PageWatch, bench: Bench) -> None:
    # how many per second is measured by `nmm-hri bench ui`, not asserted here
    page = ui.page
    page.click("#techtoggle")  # the simulated person's examples: in the technical view
    page.select_option("#example", "pick_cup")
    page.click("#act")
    ui.wait_state("acting")
    page.wait_for_function("nmm.header && nmm.header.overlay.pointed === 'cup_red'",
                           timeout=20000)
    ui.screenshot("pointing_highlight")
    fps = _fps(ui, 1.5)  # the arm moves and holds: frames are rendered afresh
    print(f"frames/s while pointing: {fps:.1f}")
    bench["fps_page_pointing"] = round(fps, 1)
    assert fps > 0, "no frame reached the page while the person pointed"
    state = ui.wait_state("confirm", "clarify", "idle", timeout_s=30)
    assert state == "confirm", page.inner_text("#status")
    transcript = page.inner_text("#transcript")
    assert "this" in transcript and "cup_red" in transcript  # the pronoun's moment, marked
    page.click("#techtoggle")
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
    assert "red cup" in buttons and "blue cup" in buttons  # names, never ids
    page.wait_for_function("nmm.header.candidates.length === 2", timeout=5000)
    ui.screenshot("question")
    page.fill("#text", "the blue one")
    page.press("#text", "Enter")
    ui.wait_state("confirm")
    assert "blue cup" in page.inner_text("#program")
    page.click("#cancel")
    ui.wait_state("idle")
    assert ui.errors == []


def test_spoken_feedback_asks_aloud_and_a_tap_answers(ui: PageWatch, served: Served,
                                                       bench: Bench) -> None:
    page = ui.page
    if not served.get("/api/info")["voice"]["available"]:
        assert page.is_disabled("#voice")
        pytest.skip("no offline voice: " + served.get("/api/info")["voice"]["reason"])
    page.check("#voice")  # opt-in
    page.wait_for_function("nmm.connected")
    n = page.evaluate("nmm.spoken.length")
    t0 = time.monotonic()
    page.fill("#text", "pick the cup")
    page.press("#text", "Enter")
    ui.wait_state("clarify")
    assert "which cup" in page.inner_text("#robotsays").lower()
    page.wait_for_function(f"nmm.spoken.length > {n}", timeout=60000)
    bench["tts_question_to_page_s"] = round(time.monotonic() - t0, 2)
    rec = page.evaluate("nmm.spoken.slice(-1)[0]")
    assert "which cup" in rec["text"].lower() and "error" not in rec, rec
    assert rec["duration"] > 1.0 and rec["bytes"] > 20000, rec  # the browser decoded it
    ui.screenshot("spoken_question")
    data = urllib.request.urlopen(served.url + f"/api/speech/{rec['id']}.wav", timeout=5).read()
    channels, rate, duration = _wav_info(data)
    # the page decodes at its own output rate, so compare durations
    assert channels == 1 and rate >= 16000 and abs(duration - rec["duration"]) < 0.05
    t1 = time.monotonic()
    ui.tap("cup_blue")  # a tap answers the spoken question
    ui.wait_state("confirm")
    page.wait_for_function(f"nmm.spoken.length > {n + 1}", timeout=60000)
    bench["tts_answer_to_page_s"] = round(time.monotonic() - t1, 2)  # the voice is loaded
    said = page.evaluate("nmm.spoken.slice(-1)[0].text")
    assert said == "I will pick up the blue cup. Shall I go ahead?", said
    bench["tts_voice"] = served.get("/api/info")["voice"]["voice"]
    page.uncheck("#voice")
    page.click("#cancel")
    ui.wait_state("idle")
    assert page.evaluate("nmm.spoken.filter(r => r.error).map(r => r.error)") == []
    assert ui.errors == []


def test_a_spoken_answer_resolves_the_question(page_hearing: Any, served: Served,
                                               bench: Bench) -> None:
    if not served.get("/api/info")["speech"]["available"]:
        pytest.skip("speech recognition is not installed")
    ui, wav = page_hearing("the red one")
    page = ui.page
    page.fill("#text", "pick the cup")
    page.press("#text", "Enter")
    ui.wait_state("clarify")
    answers = ui.event_count("answer")
    _say_into_the_microphone(ui, wav)
    answer = ui.wait_event("answer", after=answers, timeout_s=90)
    bench["spoken_answer"] = answer
    assert answer["object"] == "cup_red" and "red" in answer["said"].lower(), answer
    ui.wait_state("confirm", timeout_s=10)
    assert "pick up the red cup" in page.inner_text("#program")
    page.click("#cancel")
    ui.wait_state("idle")
    assert ui.errors == []


def test_tap_cup_and_plate_then_text_runs_the_program(ui: PageWatch, served: Served,
                                                      bench: Bench) -> None:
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
    assert "safe to run" in page.evaluate("nmm.view.verdict")
    ui.screenshot("confirm")
    results = ui.event_count("result_view")
    steps = ui.event_count("step")
    page.click("#confirm")
    ui.wait_state("running")
    frames0, t0, stream0 = page.evaluate("nmm.frames"), time.monotonic(), _stream(served)
    load0 = os.getloadavg()[0]
    ui.wait_event("step", after=steps + 1, timeout_s=90)  # the second step has started
    page.wait_for_function("document.querySelectorAll('#progress li.done').length >= 1")
    ui.screenshot("running")
    result = ui.wait_event("result_view", after=results, timeout_s=120)
    wall = time.monotonic() - t0
    frames = page.evaluate("nmm.frames") - frames0
    stream = _stream(served)
    motion_fps = frames / wall
    print(f"frames/s during the motion: {motion_fps:.1f}")
    bench["pick_and_place"] = {
        "fps_page": round(motion_fps, 1), "frames_page": frames, "wall_s": round(wall, 1),
        # distinct images rendered per second (the rest re-send an unchanged scene)
        "fps_rendered": round((stream["rendered"] - stream0["rendered"]) / wall, 1),
        "frames_dropped": stream["dropped"] - stream0["dropped"],
        "render_ms_mean": stream["render_ms_mean"], "lag_ms_mean": stream["lag_ms_mean"],
        "load_avg_1min": round((load0 + os.getloadavg()[0]) / 2, 2)}
    assert result["status"] == "succeeded", result
    # the frame rate is reported by `nmm-hri bench ui` (a timed assertion failed on a busy
    # machine); here only that frames kept arriving during the motion
    assert frames > 0, "no frame reached the page during the motion"
    assert [s["ok"] for s in result["steps"]] == [True, True]
    ui.wait_state("idle")
    assert page.locator("#progress li.done").count() == 2
    assert page.inner_text("#outcome").startswith("Done")
    objects = {o["id"]: o for o in page.evaluate("nmm.header.scene3d.objects")}
    cup, plate = objects["cup_red"]["p"], objects["plate"]["p"]
    assert abs(cup[0] - plate[0]) < 0.06 and abs(cup[1] - plate[1]) < 0.06  # on the plate
    ui.screenshot("done")
    assert ui.errors == []


def test_microphone_hears_a_real_voice_and_the_command_runs(
        ui: PageWatch, served: Served, spoken_wav: Any, bench: Bench) -> None:
    page = ui.page
    speech = served.get("/api/info")["speech"]
    if not speech["available"]:  # the page must say so, and typing must still work
        assert "not installed" in page.inner_text("#micstatus")
        assert page.is_disabled("#mic")
        return
    if spoken_wav.path is None:
        pytest.skip(f"no voice to feed the fake microphone: {spoken_wav.reason}")
    n0 = speech["samples_received"]
    outcomes, results = ui.event_count("outcome_view"), ui.event_count("result_view")
    _say_into_the_microphone(ui, spoken_wav)
    assert page.evaluate("nmm.state") == "listening"
    t_release = time.monotonic()
    assert page.evaluate("nmm.audioChunks || 0") >= 5
    view = ui.wait_event("outcome_view", after=outcomes, timeout_s=90)  # the ASR answered
    bench["mic"] = {"voice": spoken_wav.voice, "asr": speech["name"],
                    "release_to_outcome_s": round(time.monotonic() - t_release, 2)}
    received = served.get("/api/info")["speech"]["samples_received"] - n0
    assert received >= 16000 * 2, f"only {received} samples reached the server"
    heard = " ".join(w["text"] for w in view["transcript"]).lower()
    bench["mic"]["transcript"] = heard
    print(f"heard through the browser microphone: {heard!r}")
    assert all(w in heard for w in ("pick", "blue", "cup", "yellow", "bowl")), heard
    assert view["verdict"] == "ok", (view["verdict_words"], view["program_words"])
    ui.wait_state("confirm", timeout_s=10)
    program = page.inner_text("#program")
    assert "pick up the blue cup" in program and "yellow bowl" in program, program
    page.click("#confirm")
    result = ui.wait_event("result_view", after=results, timeout_s=120)
    assert result["status"] == "succeeded", result
    ui.wait_state("idle")
    objects = {o["id"]: o for o in page.evaluate("nmm.header.scene3d.objects")}
    cup, bowl = objects["cup_blue"]["p"], objects["bowl_yellow"]["p"]
    assert abs(cup[0] - bowl[0]) < 0.06 and abs(cup[1] - bowl[1]) < 0.06  # in the bowl
    assert ui.errors == []


def test_stop_during_a_motion_halts_the_arm_within_200_ms(ui: PageWatch, served: Served,
                                                          bench: Bench) -> None:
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
    bench["stop"] = report
    assert report["joint_speed_at_stop_rad_s"] > 0.05, f"the arm was not moving: {report}"
    assert report["latency_ms"] <= 200.0, report
    assert "Stopped" in page.inner_text("#outcome")
    time.sleep(1.0)
    tcp1 = page.evaluate("nmm.header.scene3d.tcp")
    assert max(abs(a - b) for a, b in zip(tcp0, tcp1, strict=True)) < 0.1  # it did not go on
    ui.screenshot("stopped")
    assert served.get("/api/stats")["stop_latencies_ms"]
    assert ui.errors == []


def test_with_the_microphone_always_on_a_command_needs_no_button(
        page_hearing: Any, served: Served, bench: Bench) -> None:
    """"Listen all the time" on: Chromium's fake microphone says the command (Piper's voice)
    with no button held; the listener cuts the utterance from the stream (Silero VAD), the
    speech stage recognises it, and the robot asks to go ahead with the right program."""
    info = served.get("/api/info")
    if not info["listener"]["available"]:
        pytest.skip(f"no command listener: {info['listener']['reason']}")
    ui, _ = page_hearing("pick the blue cup, and put it in the yellow bowl")
    page = ui.page
    ui.wait_state("idle")
    assert "no button" in page.inner_text("#alwaysrow").lower()
    outcomes = ui.event_count("outcome_view")
    heard0 = info["listener"]["utterances"]
    t0 = time.monotonic()
    page.check("#always")  # the microphone opens and says the command; nothing is held
    view = ui.wait_event("outcome_view", after=outcomes, timeout_s=90)
    bench["always_on"] = {"open_to_outcome_s": round(time.monotonic() - t0, 2)}
    assert page.get_attribute("#mic", "aria-pressed") == "false"  # the button was never held
    assert served.get("/api/info")["listener"]["utterances"] > heard0
    heard = " ".join(w["text"] for w in view["transcript"]).lower()
    bench["always_on"]["transcript"] = heard
    assert all(w in heard for w in ("pick", "blue", "cup", "yellow", "bowl")), heard
    ui.wait_state("confirm", timeout_s=10)
    program = page.inner_text("#program")
    assert "pick up the blue cup" in program and "yellow bowl" in program, program
    page.click("#cancel")
    page.uncheck("#always")
    ui.wait_state("idle")
    assert ui.errors == []
