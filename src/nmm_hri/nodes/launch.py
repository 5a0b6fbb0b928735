"""Start a router and every stage as its own process on one machine (tests, benchmarks).

    with launch_cluster(port=17447, session="examples/pick_cup.json") as cluster:
        cluster.wait_ready()
        ...
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import IO, Any

from nmm_hri.nodes.keys import STAGES


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Cluster:
    endpoint: str
    procs: dict[str, subprocess.Popen[str]] = field(default_factory=dict)
    logs: dict[str, list[str]] = field(default_factory=dict)
    ui_lines: list[str] = field(default_factory=list)

    def kill(self, stage: str) -> None:
        """SIGKILL: the process gets no chance to say goodbye."""
        self.procs[stage].send_signal(signal.SIGKILL)
        self.procs[stage].wait(5)

    def alive(self, stage: str) -> bool:
        return self.procs[stage].poll() is None

    def wait_ui(self, predicate: Any, timeout_s: float = 30.0) -> dict[str, Any] | None:
        """The first ui JSON event for which predicate(event) is true (None on timeout)."""
        import json

        deadline, seen = time.monotonic() + timeout_s, 0
        while time.monotonic() < deadline:
            while seen < len(self.ui_lines):
                line = self.ui_lines[seen]
                seen += 1
                try:
                    event = json.loads(line)
                except ValueError:
                    continue
                if predicate(event):
                    return dict(event)
            time.sleep(0.02)
        return None

    def wait_ready(self, stages: Sequence[str] = STAGES, timeout_s: float = 60.0) -> bool:
        up: set[str] = set()
        want = set(stages) - {"ui"}

        def seen(event: dict[str, Any]) -> bool:
            if event.get("event") == "node_up":
                up.add(event["stage"])
            return up >= want

        return self.wait_ui(seen, timeout_s) is not None


def _pump(stream: IO[str], sink: list[str]) -> None:
    for line in stream:
        sink.append(line.rstrip("\n"))


@contextmanager
def launch_cluster(*, port: int | None = None, session: str | None = None, rate: float = 0.0,
                   robot: str = "sim", pace: float = 0.0, require: str = "ui,speech",
                   stages: Sequence[str] = STAGES, rig: str = "default",
                   extra_env: dict[str, str] | None = None) -> Iterator[Cluster]:
    endpoint = f"tcp/127.0.0.1:{port or free_port()}"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "PYTHONUNBUFFERED": "1", **(extra_env or {})}
    cluster = Cluster(endpoint)
    base = [sys.executable, "-m", "nmm_hri.nodes"]

    def spawn(stage: str, *args: str) -> None:
        p = subprocess.Popen([*base, stage, *args], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
        cluster.procs[stage] = p
        cluster.logs[stage] = []
        threading.Thread(target=_pump, args=(p.stderr, cluster.logs[stage]), daemon=True).start()
        sink = cluster.ui_lines if stage == "ui" else cluster.logs[stage]
        threading.Thread(target=_pump, args=(p.stdout, sink), daemon=True).start()

    try:
        spawn("router", "--listen", endpoint)
        time.sleep(0.3)
        common = ["--connect", endpoint, "--rig", rig]
        for stage in stages:
            if stage == "ui":
                spawn("ui", *common, "--jsonl")
            elif stage == "sensors":
                spawn("sensors", *common, "--rate", str(rate),
                      *(["--session", session] if session else []))
            elif stage == "execution":
                spawn("execution", *common, "--robot", robot, "--pace", str(pace),
                      "--require", require)
            else:
                spawn(stage, *common)
        yield cluster
    finally:
        for stage, p in cluster.procs.items():
            if p.poll() is None and stage != "router":
                p.terminate()
        for stage, p in cluster.procs.items():
            if stage != "router":
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    p.kill()
        router = cluster.procs.get("router")
        if router is not None and router.poll() is None:
            router.terminate()
            try:
                router.wait(5)
            except subprocess.TimeoutExpired:
                router.kill()
