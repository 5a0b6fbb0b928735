"""The page in headless Firefox (Debian's firefox-esr), driven over WebDriver BiDi.

Playwright cannot drive Debian's Firefox (it needs its own patched build, a download);
Firefox itself speaks WebDriver BiDi (`--remote-debugging-port`), so a small client over the
`websockets` package the server already needs is enough. Skipped, saying why, when no
Firefox is installed (apt-get install -y firefox-esr).
"""

from __future__ import annotations

import itertools
import json
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

Served = Any  # conftest.Served
Bench = dict[str, Any]

FIREFOX = shutil.which("firefox-esr") or shutil.which("firefox")
PREFS = {  # fake microphone without a prompt; nothing of Firefox's own goes on the network
    "media.navigator.streams.fake": True,
    "media.navigator.permission.disabled": True,
    "app.update.disabledForTesting": True,
    "browser.shell.checkDefaultBrowser": False,
    "browser.safebrowsing.update.enabled": False,
    "datareporting.policy.dataSubmissionEnabled": False,
    "toolkit.telemetry.enabled": False,
    "network.captive-portal-service.enabled": False,
    "network.connectivity-service.enabled": False,
    "extensions.update.enabled": False,
    "media.autoplay.default": 0,
    "remote.prefs.recommended": True,
}


class Bidi:
    """A WebDriver BiDi session with one tab: commands, and the events seen so far."""

    def __init__(self, socket: Any) -> None:
        self.ws = socket
        self._ids = itertools.count(1)
        self.events: list[dict[str, Any]] = []
        self.context = ""

    def cmd(self, method: str, params: dict[str, Any], timeout_s: float = 30.0) -> Any:
        i = next(self._ids)
        self.ws.send(json.dumps({"id": i, "method": method, "params": params}))
        deadline = time.monotonic() + timeout_s
        while True:
            msg = json.loads(self.ws.recv(max(0.1, deadline - time.monotonic())))
            if msg.get("id") == i:
                if msg.get("type") == "error":
                    raise AssertionError(f"{method}: {msg.get('error')}: {msg.get('message')}")
                return msg["result"]
            if msg.get("type") == "event":
                self.events.append(msg)

    def js(self, expression: str, gesture: bool = False) -> Any:
        """Evaluate in the page (awaiting a promise); returns the value as JSON data."""
        res = self.cmd("script.evaluate", {
            "expression": f"Promise.resolve(({expression})).then(v => JSON.stringify(v))",
            "awaitPromise": True,
            "target": {"context": self.context}, "userActivation": gesture})
        if res.get("type") == "exception":
            raise AssertionError(f"{expression}: {res['exceptionDetails'].get('text')}")
        value = res["result"].get("value")
        return None if value is None else json.loads(value)

    def wait(self, expression: str, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.js(expression):
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {expression}")
            time.sleep(0.1)

    def click(self, selector: str) -> None:
        """A real pointer click (press and release) in the middle of the element."""
        x, y = self.js(f"(() => {{ const e = document.querySelector({json.dumps(selector)});"
                       " e.scrollIntoView({block: 'center'}); const r = "
                       "e.getBoundingClientRect(); return [r.x + r.width / 2, "
                       "r.y + r.height / 2]; })()")
        self.cmd("input.performActions", {"context": self.context, "actions": [{
            "type": "pointer", "id": "mouse", "actions": [
                {"type": "pointerMove", "x": round(x), "y": round(y)},
                {"type": "pointerDown", "button": 0}, {"type": "pointerUp", "button": 0}]}]})

    def console_errors(self) -> list[str]:
        return [e["params"].get("text", "") for e in self.events
                if e.get("method") == "log.entryAdded" and e["params"].get("level") == "error"]

    def requests(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events
                if e.get("method") == "network.beforeRequestSent"
                and e["params"].get("context") == self.context]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def firefox(served: Served) -> Iterator[Bidi]:
    if FIREFOX is None:
        pytest.skip("no Firefox: apt-get install -y firefox-esr")
    from websockets.sync.client import connect

    port = _free_port()
    with tempfile.TemporaryDirectory() as profile:
        Path(profile, "user.js").write_text("".join(
            f"user_pref({json.dumps(k)}, {json.dumps(v)});\n" for k, v in PREFS.items()))
        proc = subprocess.Popen(
            [FIREFOX, "--headless", "--no-remote", "--profile", profile,
             f"--remote-debugging-port={port}", "about:blank"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert proc.stdout is not None
            seen = []
            for line in proc.stdout:  # Firefox says when its BiDi server listens
                seen.append(line)
                if "WebDriver BiDi listening" in line:
                    break
            else:
                pytest.fail("Firefox exited before it listened:\n" + "".join(seen))
            with connect(f"ws://127.0.0.1:{port}/session", max_size=None) as ws:
                bidi = Bidi(ws)
                bidi.cmd("session.new", {"capabilities": {}})
                bidi.cmd("session.subscribe", {"events": ["log.entryAdded",
                                                          "network.beforeRequestSent"]})
                bidi.context = bidi.cmd("browsingContext.getTree", {})["contexts"][0]["context"]
                bidi.cmd("browsingContext.setViewport", {
                    "context": bidi.context, "viewport": {"width": 1280, "height": 980}})
                bidi.cmd("browsingContext.navigate", {"context": bidi.context,
                                                      "url": served.url + "/",
                                                      "wait": "complete"})
                bidi.wait("window.nmm && nmm.frames > 2 && nmm.state !== ''")
                yield bidi
                bidi.cmd("session.end", {})
        finally:
            proc.terminate()
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()


def test_firefox_loads_the_page_without_errors_and_frames_arrive(firefox: Bidi, served: Served,
                                                                bench: Bench) -> None:
    ff = firefox
    ff.wait("nmm.info && nmm.info.objects.length > 0")
    assert ff.js("document.title").startswith("NMM-HRI")
    f0 = ff.js("nmm.frames")
    time.sleep(2.0)
    fps = (ff.js("nmm.frames") - f0) / 2.0
    bench["firefox_fps_page_at_rest"] = round(fps, 1)
    assert fps > 0, "no frame reached Firefox"  # how many per second: `nmm-hri bench ui`
    assert ff.js("nmm.header.overlay.objects.length") >= 5
    external = [u for u in ff.requests()
                if not u.startswith((served.url + "/", "ws://127.0.0.1", "data:", "blob:"))]
    assert external == []
    assert any(u.endswith("/static/app.js") for u in ff.requests())
    assert ff.console_errors() == []


def test_firefox_question_is_asked_aloud_and_a_click_answers_it(firefox: Bidi) -> None:
    ff = firefox
    if ff.js("document.getElementById('voice').disabled"):
        pytest.skip("no offline voice on the server")
    ff.click("#voice")  # a real click: it also lets the page play sound
    ff.wait("document.getElementById('voice').checked")
    n = ff.js("nmm.spoken.length")
    ff.js("nmm.send({type: 'text', text: 'pick the cup'})")
    ff.wait("nmm.state === 'clarify'")
    assert "which cup" in ff.js("document.getElementById('question').textContent").lower()
    ff.wait(f"nmm.spoken.length > {n}", timeout_s=60)
    rec = ff.js("nmm.spoken[nmm.spoken.length - 1]")
    assert "error" not in rec and rec["duration"] > 1.0, rec  # Firefox decoded the WAV
    ff.click("#candidates button.cand")  # the first candidate's button
    ff.wait("nmm.state === 'confirm'")
    assert "pick up the" in ff.js("document.getElementById('program').textContent")
    ff.click("#voice")
    ff.click("#cancel")
    ff.wait("nmm.state === 'idle'")
    assert ff.console_errors() == []


def test_firefox_microphone_streams_audio(firefox: Bidi, served: Served) -> None:
    ff = firefox
    speech = served.get("/api/info")["speech"]
    if not speech["available"]:
        pytest.skip("speech recognition is not installed on the server")
    n0 = speech["samples_received"]
    ff.js("nmm.micStart()", gesture=True)  # Firefox's fake microphone: a tone
    status = ff.js("document.getElementById('micstatus').textContent")
    if "does not start" in status:  # the page said why, and nothing hangs
        assert ff.js("document.getElementById('mic').getAttribute('aria-pressed')") == "false"
        pytest.skip(f"headless Firefox here has no audio output: {status}")
    ff.wait("document.getElementById('mic').getAttribute('aria-pressed') === 'true'")
    time.sleep(1.5)
    ff.js("nmm.micStop()")
    assert ff.js("nmm.audioChunks || 0") >= 5
    received = served.get("/api/info")["speech"]["samples_received"] - n0
    assert received >= 16000, f"only {received} samples reached the server"
    ff.wait("['idle', 'clarify', 'confirm'].indexOf(nmm.state) >= 0", timeout_s=90)
    if ff.js("nmm.state") != "idle":  # a question has its own Cancel button
        ff.click("#cancel" if ff.js("nmm.state") == "confirm" else "#candidates button.cancel")
        ff.wait("nmm.state === 'idle'")
    assert ff.console_errors() == []


class _FirefoxPage:
    """The few Playwright page calls the simple-view checks use, over WebDriver BiDi."""

    def __init__(self, bidi: Bidi, width: int, height: int) -> None:
        self.bidi = bidi
        self.viewport_size = {"width": width, "height": height}

    def evaluate(self, expression: str) -> Any:
        return self.bidi.js(expression)

    def add_script_tag(self, content: str) -> None:  # evaluated as a script, not a tag
        res = self.bidi.cmd("script.evaluate", {"expression": content, "awaitPromise": False,
                                                "target": {"context": self.bidi.context}})
        assert res.get("type") != "exception", res

    def wait_for_timeout(self, ms: float) -> None:
        time.sleep(ms / 1000)


@pytest.mark.parametrize("size", [(1280, 800), (390, 844)])
def test_firefox_one_screen_plain_words_and_axe_at_both_sizes(firefox: Bidi,
                                                              size: tuple[int, int]) -> None:
    from .test_simple_view import AXE, assert_plain, axe_check, one_screen

    if not AXE.exists():
        pytest.skip(f"axe-core is not installed at {AXE}: `make test` installs it")
    ff = firefox
    width, height = size
    ff.cmd("browsingContext.setViewport", {"context": ff.context,
                                           "viewport": {"width": width, "height": height}})
    page = _FirefoxPage(ff, width, height)
    ff.wait("['idle', 'done', 'stopped'].indexOf(nmm.phase) >= 0")
    time.sleep(0.3)
    where = f"firefox {width}x{height}"
    one_screen(page, f"{where} idle")
    assert_plain(page, f"{where} idle")
    violations = axe_check(page, f"{where} idle")
    ff.js("nmm.send({type: 'text', text: 'pick the cup'})")
    ff.wait("nmm.phase === 'question'")
    time.sleep(0.3)
    one_screen(page, f"{where} question")
    assert_plain(page, f"{where} question")
    violations += axe_check(page, f"{where} question")
    ff.click("#candidates button.cancel")
    ff.wait("nmm.phase === 'idle'")
    ff.cmd("browsingContext.setViewport", {"context": ff.context,
                                           "viewport": {"width": 1280, "height": 980}})
    assert violations == [], "\n".join(violations)
    assert ff.console_errors() == []


def _tap_object(ff: Bidi, object_id: str) -> None:
    """A real pointer click in the middle of the object's tap area on the camera view."""
    box = ff.js(f"nmm.tapAreas().find(a => a.id === {json.dumps(object_id)}).box")
    ff.cmd("input.performActions", {"context": ff.context, "actions": [{
        "type": "pointer", "id": "mouse", "actions": [
            {"type": "pointerMove", "x": round((box["left"] + box["right"]) / 2),
             "y": round((box["top"] + box["bottom"]) / 2)},
            {"type": "pointerDown", "button": 0}, {"type": "pointerUp", "button": 0}]}]})


@pytest.mark.parametrize("size", [(1280, 800), (390, 844)])
def test_firefox_full_flow_tap_answer_confirm_reload_and_stop_at_both_sizes(
        firefox: Bidi, size: tuple[int, int]) -> None:
    """Tap an object, answer a question with a tap, go ahead, reload the page mid-motion (it
    shows the present motion), STOP (the arm halts, every part of the page says so), and the
    next command starts clean: in Firefox, at a desktop and a phone size."""
    from .test_simple_view import assert_plain, one_screen

    ff = firefox
    width, height = size
    ff.cmd("browsingContext.setViewport", {"context": ff.context,
                                           "viewport": {"width": width, "height": height}})
    page = _FirefoxPage(ff, width, height)
    where = f"firefox {width}x{height}"
    ff.wait("['idle', 'done', 'stopped'].indexOf(nmm.phase) >= 0")
    _tap_object(ff, "bottle")  # a tap on the camera view selects it
    ff.wait("nmm.state === 'listening' && nmm.view.selected.length === 1")
    ff.js("nmm.send({type: 'cancel'})")
    ff.wait("nmm.state === 'idle'")
    ff.js("nmm.send({type: 'text', text: 'pick the cup'})")  # two cups: a question
    ff.wait("nmm.phase === 'question'")
    ff.click("#candidates button.cand")  # answered by a tap on its big button
    ff.wait("nmm.state === 'confirm'")
    assert "pick up the" in ff.js("document.getElementById('program').textContent")
    ff.click("#confirm")
    ff.wait("nmm.phase === 'moving' && nmm.header.arm_speed > 0.2", timeout_s=60)
    one_screen(page, f"{where} moving")
    assert_plain(page, f"{where} moving")
    ff.cmd("browsingContext.reload", {"context": ff.context, "wait": "complete"})
    ff.wait("window.nmm && nmm.view && nmm.frames > 1", timeout_s=30)
    assert ff.js("nmm.phase") == "moving", "a page opened mid-motion shows the motion"
    ff.click("#stop")
    ff.wait("nmm.phase === 'stopped'", timeout_s=30)
    status = ff.js("document.getElementById('status').innerText")
    outcome = ff.js("document.getElementById('outcome').innerText")
    assert "Stopped" in status and "Stopped" in outcome, (status, outcome)
    one_screen(page, f"{where} stopped")
    assert_plain(page, f"{where} stopped")
    ff.js("nmm.send({type: 'text', text: 'pick the cup'})")
    ff.wait("nmm.phase === 'question'")
    assert ff.js("document.getElementById('outcome').offsetParent") is None  # nothing old
    ff.click("#candidates button.cancel")
    ff.wait("nmm.phase === 'idle'")
    ff.cmd("browsingContext.setViewport", {"context": ff.context,
                                           "viewport": {"width": 1280, "height": 980}})
    assert ff.console_errors() == []
