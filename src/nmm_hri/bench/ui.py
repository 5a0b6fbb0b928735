"""`nmm-hri bench ui`: camera frames per second that reach a client of `nmm-hri serve`.

The server runs as its own process (`python -m nmm_hri.ui`, the simulated scene, twice real
time by default) as the page's tests start it. A websocket client, the page's own protocol,
counts the binary camera frames it receives, at rest and during a pick and place (tap the
red cup, tap the plate, "pick this and put it there", confirm). With playwright and a
chromium installed, the real page is opened too and its own frame counter (`nmm.frames`) is
read over the same intervals. Then STOP is pressed mid-motion in ten picks: the server's
stop report gives the time from the press to standstill (goal: p95 <= 100 ms).

The frame rate used to be asserted by the browser tests (>= 10 frames/s), which failed on a
busy machine; it is a measurement, so it is reported here against its goal.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from nmm_hri.errors import NmmHriError

GOAL_FPS = 10.0
CHROMIUM = os.environ.get("NMM_HRI_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


class UiBenchError(NmmHriError):
    """The server did not start or the command did not complete."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _get(url: str) -> Any:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())


@contextlib.contextmanager
def _server(time_scale: float, fps: float, log_dir: Path,
            start_timeout_s: float = 120.0) -> Iterator[str]:
    port = _free_port()
    log = log_dir / "server.log"
    env = dict(os.environ)  # python -m nmm_hri.ui picks the GL backend when MUJOCO_GL is unset
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "nmm_hri.ui", "--port", str(port), "--time-scale",
             str(time_scale), "--fps", str(fps), "--voice", "off"],
            stdout=out, stderr=subprocess.STDOUT, env=env)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + start_timeout_s
        while True:
            if proc.poll() is not None:
                raise UiBenchError(f"the server exited ({proc.returncode}):\n"
                                   f"{log.read_text()[-2000:]}")
            with contextlib.suppress(OSError, ValueError):
                if _get(url + "/api/info")["ready"]:
                    break
            if time.monotonic() > deadline:
                raise UiBenchError(f"the server did not start in {start_timeout_s:.0f} s:\n"
                                   f"{log.read_text()[-2000:]}")
            time.sleep(0.3)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


class _Client:
    """A websocket client of /ws that counts camera frames and keeps the JSON messages."""

    def __init__(self, url: str) -> None:
        from websockets.sync.client import connect

        # entered as its context manager (closed in close()); websockets warns otherwise
        self.ws = connect(url.replace("http", "ws", 1) + "/ws", max_size=None).__enter__()
        self.frames = 0
        self.state = ""
        self.events: list[dict[str, Any]] = []
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._read, name="bench-ui-ws", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            for msg in self.ws:
                with self._cv:
                    if isinstance(msg, bytes):
                        self.frames += 1
                    else:
                        data = json.loads(msg)
                        if data.get("type") == "state":
                            self.state = str(data.get("state", ""))
                        elif data.get("type") == "event" and not data.get("replay"):
                            self.events.append(data)
                    self._cv.notify_all()
        except ConnectionClosed:
            pass
        finally:
            with self._cv:
                self._closed = True
                self._cv.notify_all()

    def send(self, **msg: Any) -> None:
        self.ws.send(json.dumps(msg))

    def wait(self, pred: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while not pred():
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    raise UiBenchError(f"no {what} after {timeout_s:.0f} s "
                                       f"(state {self.state!r})")
                self._cv.wait(min(left, 0.5))

    def event_count(self, kind: str) -> int:
        with self._cv:
            return sum(1 for e in self.events if e.get("kind") == kind)

    def last_event(self, kind: str) -> dict[str, Any]:
        with self._cv:
            return dict(next(e for e in reversed(self.events) if e.get("kind") == kind))

    def close(self) -> None:
        self.ws.close()
        self._thread.join(5)


@contextlib.contextmanager
def _page(url: str) -> Iterator[tuple[Any, str]]:
    """(the page, "") in headless chromium, or (None, why not)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        yield None, "playwright is not installed"
        return
    exe = CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
    if exe is None:
        yield None, f"no chromium at {CHROMIUM}"
        return
    with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=exe, headless=True, args=CHROMIUM_FLAGS,
            bypass_csp=True, viewport={"width": 1280, "height": 980})
        try:
            page = ctx.new_page()
            page.goto(url + "/")
            page.wait_for_function("window.nmm && nmm.frames > 2", timeout=30000)
            yield page, ""
        finally:
            ctx.close()


def _counts(client: _Client, page: Any) -> tuple[int, int | None, float]:
    with client._cv:
        n = client.frames
    return n, (int(page.evaluate("nmm.frames")) if page is not None else None), \
        time.monotonic()


def _rates(a: tuple[int, int | None, float], b: tuple[int, int | None, float]
           ) -> dict[str, Any]:
    wall = max(b[2] - a[2], 1e-9)
    out: dict[str, Any] = {"wall_s": round(wall, 2), "frames_ws": b[0] - a[0],
                           "fps_ws": round((b[0] - a[0]) / wall, 1)}
    if a[1] is not None and b[1] is not None:
        out["frames_page"] = b[1] - a[1]
        out["fps_page"] = round((b[1] - a[1]) / wall, 1)
    return out


GOAL_STOP_P95_MS = 100.0
STOP_OBJECTS = ("cup_blue", "bottle", "cup_red", "rubbish", "towel")  # picked, then STOP


def _stop_trials(client: _Client, n: int, timeout_s: float) -> dict[str, Any]:
    """n times: tap an object, "pick this", confirm, and press STOP once the arm has moved
    for a moment (0.2-0.6 s, varied); the server's stop report gives the simulated time
    from the press until every joint is under 0.02 rad/s, and how far the tool went on."""
    latencies, excursions = [], []
    for k in range(n):
        client.send(type="tap", object=STOP_OBJECTS[k % len(STOP_OBJECTS)])
        client.wait(lambda: client.state == "listening", timeout_s, "listening state")
        client.send(type="text", text="pick this")
        client.wait(lambda: client.state in ("confirm", "clarify", "idle"), timeout_s,
                    "confirmation")
        if client.state != "confirm":
            raise UiBenchError(f"stop trial {k + 1}: 'pick this' was not understood "
                               f"(state {client.state})")
        reports = client.event_count("stop_report")
        client.send(type="confirm")
        client.wait(lambda: client.state == "running", timeout_s, "motion")
        time.sleep(0.2 + 0.1 * (k % 5))
        client.send(type="stop", source="bench")
        def reported(before: int = reports) -> bool:
            return client.event_count("stop_report") > before

        client.wait(reported, timeout_s, "stop report")
        report = client.last_event("stop_report")["payload"]
        latencies.append(float(report["latency_ms"]))
        excursions.append(float(report["tcp_max_excursion_mm"]))
        client.wait(lambda: client.state == "idle", timeout_s, "idle after STOP")
    ordered = sorted(latencies)
    p95 = ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)]
    return {"n": n, "latency_ms": latencies, "latency_ms_p95": p95,
            "latency_ms_max": max(latencies), "tcp_excursion_mm_max": max(excursions),
            "goal_p95_ms": GOAL_STOP_P95_MS, "meets_goal": p95 <= GOAL_STOP_P95_MS}


def run_ui_bench(*, time_scale: float = 2.0, fps: float = 15.0, rest_s: float = 2.0,
                 browser: bool = True, timeout_s: float = 120.0,
                 stop_trials: int = 10) -> dict[str, Any]:
    """Frames per second reaching a websocket client (and the page) at rest and during a
    pick and place; STOP to standstill over stop_trials motions; the server's own stream
    statistics; the load while measuring."""
    result: dict[str, Any] = {"goal_fps": GOAL_FPS, "server_fps": fps,
                              "time_scale": time_scale, "cpu_count": os.cpu_count()}
    load0 = os.getloadavg()[0]
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(tempfile.TemporaryDirectory())
        url = stack.enter_context(_server(time_scale, fps, Path(tmp)))
        page, why = stack.enter_context(_page(url)) if browser else (None, "not asked")
        if page is None:
            result["page"] = f"not measured: {why}"
        client = _Client(url)
        try:
            client.wait(lambda: client.frames > 2 and client.state != "", 30, "frames")
            a = _counts(client, page)
            time.sleep(rest_s)
            result["at_rest"] = _rates(a, _counts(client, page))

            client.send(type="tap", object="cup_red")
            client.wait(lambda: client.state == "listening", timeout_s, "listening state")
            client.send(type="tap", object="plate")
            client.send(type="text", text="pick this and put it there")
            client.wait(lambda: client.state in ("confirm", "clarify", "idle"), timeout_s,
                        "confirmation")
            if client.state != "confirm":
                raise UiBenchError(f"the command was not understood: state {client.state}")
            results = client.event_count("result_view")
            stream0 = _get(url + "/api/stats")["stream"] or {}
            client.send(type="confirm")
            a = _counts(client, page)
            client.wait(lambda: client.event_count("result_view") > results, timeout_s,
                        "result")
            b = _counts(client, page)
            stream = _get(url + "/api/stats")["stream"] or {}
            motion = _rates(a, b)
            motion["status"] = client.last_event("result_view")["payload"].get("status")
            motion["fps_rendered"] = round(
                (stream.get("rendered", 0) - stream0.get("rendered", 0)) / motion["wall_s"], 1)
            motion["frames_dropped"] = stream.get("dropped", 0) - stream0.get("dropped", 0)
            motion["render_ms_mean"] = stream.get("render_ms_mean")
            motion["lag_ms_mean"] = stream.get("lag_ms_mean")
            result["pick_and_place"] = motion
            if stop_trials:
                client.wait(lambda: client.state == "idle", timeout_s, "idle")
                result["stop"] = _stop_trials(client, stop_trials, timeout_s)
        finally:
            client.close()
    result["load_avg_1min"] = round((load0 + os.getloadavg()[0]) / 2, 2)
    key = "fps_page" if "fps_page" in result["pick_and_place"] else "fps_ws"
    result["fps_during_motion"] = result["pick_and_place"][key]
    result["measured_at"] = "page" if key == "fps_page" else "websocket client"
    result["meets_goal"] = result["fps_during_motion"] >= GOAL_FPS
    return result
