"""Fixtures for the web interface tests: a served simulated system and headless Chromium.

The browser tests need Debian's chromium and PyPI's playwright (never `playwright install`);
they are skipped, with the reason, only when those are absent.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = os.environ.get("NMM_HRI_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]
# the tests' screenshots go to a temporary folder (or $NMM_HRI_SCREENSHOTS, to look at
# them); the documentation's are taken by `make screenshots` (python -m
# nmm_hri.ui.screenshots), never by a test run: a test run writes no tracked file
SCREENSHOTS_ENV = "NMM_HRI_SCREENSHOTS"
BENCH_JSON = Path(__file__).resolve().parents[2] / "out" / "ui" / "bench.json"
# what the fake microphone says (a real synthesised voice, fed through the browser's
# capture path); lead and tail silence leave room for the capture to open and close
SPOKEN_COMMAND = "pick the blue cup, and put it in the yellow bowl"
SPOKEN_LEAD_S, SPOKEN_TAIL_S = 1.0, 3.0


def _missing(*modules: str) -> list[str]:
    return [m for m in modules if importlib.util.find_spec(m) is None]


def require_server_packages() -> None:
    missing = _missing("fastapi", "uvicorn", "websockets", "mujoco", "PIL")
    if missing:
        pytest.skip(f"the web interface needs {', '.join(missing)}: pip install 'nmm-hri[ui,sim]'")


def require_browser() -> None:
    if _missing("playwright"):
        pytest.skip("playwright is not installed (pip install playwright; the browser is "
                    "Debian's chromium, never `playwright install`)")
    if not (Path(CHROMIUM).exists() or shutil.which("chromium")):
        pytest.skip(f"no chromium at {CHROMIUM}: apt-get install -y chromium chromium-driver")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Served:
    def __init__(self, url: str, proc: subprocess.Popen[bytes], log: Path) -> None:
        self.url, self.proc, self.log = url, proc, log

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(self.url + path, timeout=5) as r:
            return json.loads(r.read())


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """`python -m nmm_hri.ui` in a subprocess, at twice real time (one per test module)."""
    require_server_packages()
    port = _free_port()
    log = tmp_path_factory.mktemp("ui") / "server.log"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "nmm_hri.ui", "--port", str(port),
                                 "--time-scale", "2", "--fps", "15"],
                                stdout=out, stderr=subprocess.STDOUT, env=env)
    served = Served(f"http://127.0.0.1:{port}", proc, log)
    deadline = time.monotonic() + 90
    while True:
        if proc.poll() is not None:
            pytest.fail(f"the server exited ({proc.returncode}):\n{log.read_text()}")
        try:
            if served.get("/api/info")["ready"]:
                break
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the server did not start in 90 s:\n{log.read_text()}")
        time.sleep(0.3)
    yield served
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


class SpokenWav:
    def __init__(self, path: Path | None, duration_s: float, voice: str, reason: str) -> None:
        self.path, self.duration_s, self.voice, self.reason = path, duration_s, voice, reason
        self.tail_s = SPOKEN_TAIL_S


def spoken_wav_of(text: str, folder: Path) -> SpokenWav:
    """`text` said by Piper (else espeak-ng) through nmm_hri.speech.tts, as a WAV file."""
    try:
        from nmm_hri.speech.tts import synthesise
        from nmm_hri.ui.voice import detect_voice, wav_bytes
    except ImportError as exc:
        return SpokenWav(None, 0.0, "", f"the speech package does not import: {exc}")
    voice, reason = detect_voice("auto")
    if voice is None:
        return SpokenWav(None, 0.0, "", reason)
    res = synthesise(text, voice=voice, lead_s=SPOKEN_LEAD_S, tail_s=SPOKEN_TAIL_S)
    path = folder / ("_".join(text.replace(",", "").split()) + ".wav")
    path.write_bytes(wav_bytes(res.samples, res.sample_rate_hz))
    return SpokenWav(path, res.duration_s, voice, "")


@pytest.fixture(scope="module")
def spoken_wav(tmp_path_factory: pytest.TempPathFactory) -> SpokenWav:
    return spoken_wav_of(SPOKEN_COMMAND, tmp_path_factory.mktemp("mic"))


@pytest.fixture(scope="module")
def playwright() -> Iterator[Any]:
    require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@contextlib.contextmanager
def launch(playwright: Any, wav: SpokenWav | None) -> Iterator[Any]:
    """Headless Chromium whose fake microphone says the WAV (once per capture), or beeps."""
    mic = ["--use-fake-device-for-media-stream", "--use-fake-ui-for-media-stream"]
    if wav is not None and wav.path is not None:
        mic.append(f"--use-file-for-fake-audio-capture={wav.path}%noloop")
    with tempfile.TemporaryDirectory() as profile:
        # bypass_csp: Playwright's own wait_for_function evaluates strings, which the page's
        # Content-Security-Policy (rightly) forbids; external requests are checked below.
        ctx = playwright.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True,
            args=[*CHROMIUM_FLAGS, *mic],
            bypass_csp=True, viewport={"width": 1280, "height": 980})
        try:
            yield ctx
        finally:
            ctx.close()


@pytest.fixture(scope="module")
def browser_context(playwright: Any, spoken_wav: SpokenWav) -> Iterator[Any]:
    with launch(playwright, spoken_wav) as ctx:
        yield ctx


@pytest.fixture(scope="session")
def screenshots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where PageWatch.screenshot writes: $NMM_HRI_SCREENSHOTS, else a temporary folder."""
    chosen = os.environ.get(SCREENSHOTS_ENV)
    return Path(chosen) if chosen else tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="session")
def bench() -> Iterator[dict[str, Any]]:
    """Figures the browser tests measure, written to out/ui/bench.json at the end."""
    figures: dict[str, Any] = {"machine": f"{os.cpu_count()} CPU cores",
                               "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    yield figures
    BENCH_JSON.parent.mkdir(parents=True, exist_ok=True)
    BENCH_JSON.write_text(json.dumps(figures, indent=2) + "\n")


class PageWatch:
    """A page with every console error, page error and request recorded."""

    def __init__(self, page: Any, origin: str, screenshots: Path) -> None:
        self.page = page
        self.origin = origin
        self.screenshots = screenshots
        self.errors: list[str] = []
        self.requests: list[str] = []
        page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}")
                if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        page.on("request", lambda r: self.requests.append(r.url))

    def external_requests(self) -> list[str]:
        return [u for u in self.requests
                if not (u.startswith(self.origin + "/") or u.startswith("ws://127.0.0.1")
                        or u.startswith(("data:", "blob:")))]

    def tap(self, object_id: str) -> None:
        """Click the middle of the object's box on the camera view."""
        page = self.page
        box = page.evaluate(
            f"nmm.header.overlay.objects.find(o => o.id === {json.dumps(object_id)}).box")
        w, h = page.evaluate("[nmm.header.overlay.w, nmm.header.overlay.h]")
        r = page.locator("#camera").bounding_box()
        page.mouse.click(r["x"] + (box[0] + box[2]) / 2 * r["width"] / w,
                         r["y"] + (box[1] + box[3]) / 2 * r["height"] / h)

    def wait_state(self, *states: str, timeout_s: float = 20.0) -> str:
        self.page.wait_for_function(f"{json.dumps(list(states))}.indexOf(nmm.state) >= 0",
                                    timeout=timeout_s * 1000)
        return str(self.page.evaluate("nmm.state"))

    def event_count(self, kind: str) -> int:
        return int(self.page.evaluate(
            f"nmm.events.filter(e => e.kind === {json.dumps(kind)} && !e.replay).length"))

    def wait_event(self, kind: str, after: int = 0, timeout_s: float = 60.0) -> Any:
        k = json.dumps(kind)
        self.page.wait_for_function(
            f"nmm.events.filter(e => e.kind === {k} && !e.replay).length > {after}",
            timeout=timeout_s * 1000)
        return self.page.evaluate(
            f"nmm.events.filter(e => e.kind === {k} && !e.replay).slice(-1)[0].payload")

    def screenshot(self, name: str) -> Path:
        """A small PNG (256-colour palette) in the screenshots folder (see SCREENSHOTS_ENV)."""
        self.screenshots.mkdir(parents=True, exist_ok=True)
        path = self.screenshots / f"{name}.png"
        raw = self.page.screenshot()
        try:
            import io

            from PIL import Image

            img = Image.open(io.BytesIO(raw)).convert("RGB")
            img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
        except ImportError:
            path.write_bytes(raw)
        return path


def open_page(context: Any, served: Served, screenshots: Path) -> PageWatch:
    page = context.new_page()
    watch = PageWatch(page, served.url, screenshots)
    page.goto(served.url + "/")
    page.wait_for_function("window.nmm && nmm.frames > 2 && nmm.state !== ''", timeout=30000)
    return watch


@pytest.fixture()
def ui(served: Served, browser_context: Any, screenshots: Path) -> Iterator[PageWatch]:
    watch = open_page(browser_context, served, screenshots)
    yield watch
    watch.page.close()


@pytest.fixture()
def page_hearing(playwright: Any, served: Served, tmp_path: Path, screenshots: Path
                 ) -> Iterator[Callable[[str], tuple[PageWatch, SpokenWav]]]:
    """make(text): a page in a new Chromium whose microphone says `text` (a real voice)."""
    with contextlib.ExitStack() as stack:
        def make(text: str) -> tuple[PageWatch, SpokenWav]:
            wav = spoken_wav_of(text, tmp_path)
            if wav.path is None:
                pytest.skip(f"no voice to feed the fake microphone: {wav.reason}")
            ctx = stack.enter_context(launch(playwright, wav))
            return open_page(ctx, served, screenshots), wav

        yield make
