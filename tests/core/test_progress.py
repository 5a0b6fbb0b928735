"""Progress bars: on standard error, only when it is a terminal and without --quiet; never
in standard output (so --json output stays JSON)."""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import pty
import struct
import subprocess
import sys
import termios
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from nmm_hri import progress
from nmm_hri.progress import Bar

ROOT = Path(__file__).resolve().parents[2]
SESSIONS = ("examples/pick_cup.json", "examples/home.json", "examples/throw.json")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch: pytest.MonkeyPatch) -> Iterator[_Terminal]:
    """Standard error that says it is a terminal (put in place by the test: pytest's own
    capture swaps sys.stderr back between a fixture's set-up and the test)."""
    stream = _Terminal()
    yield stream
    progress.set_quiet(False)


def _use(monkeypatch: pytest.MonkeyPatch, stream: _Terminal) -> None:
    monkeypatch.setattr(sys, "stderr", stream)


def test_a_bar_on_a_terminal_iterates_every_item(terminal: _Terminal,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _use(monkeypatch, terminal)
    assert list(Bar(range(3), desc="bench fusion", unit="trial")) == [0, 1, 2]
    drawn = terminal.getvalue()
    assert "bench fusion" in drawn and "/3" in drawn, drawn


def test_no_bar_when_stderr_is_not_a_terminal(capsys: pytest.CaptureFixture[str]) -> None:
    bar = Bar(range(3), desc="bench fusion")
    assert list(bar) == [0, 1, 2]
    bar.write("a result line")
    out = capsys.readouterr()
    assert out.err == "" and out.out == "a result line\n"


def test_quiet_turns_bars_off_even_on_a_terminal(terminal: _Terminal,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _use(monkeypatch, terminal)
    assert progress.bars_enabled()
    progress.set_quiet(True)
    assert list(Bar(range(3), desc="bench fusion")) == [0, 1, 2]
    assert terminal.getvalue() == ""


def test_written_lines_go_to_stdout_not_into_the_bar(terminal: _Terminal,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    _use(monkeypatch, terminal)
    bar = Bar(["home"], desc="demo", unit="scenario")
    for name in bar:
        bar.write(f"-- {name}")
    assert capsys.readouterr().out == "-- home\n"
    assert "demo" in terminal.getvalue()


def _run_with_a_terminal_stderr(*args: str) -> tuple[subprocess.CompletedProcess[str], str]:
    """Run the CLI with stderr a pseudo-terminal and stdout a pipe: (process, stderr).
    The terminal is read while the process runs (Linux may drop what is left unread once
    the process has closed its side)."""
    master, slave = pty.openpty()
    # a terminal 100 columns wide (a new pseudo-terminal has 0, and tqdm draws nothing there)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    chunks: list[bytes] = []

    def read_until_closed() -> None:
        with contextlib.suppress(OSError):  # EIO: the other side is closed
            while chunk := os.read(master, 65536):
                chunks.append(chunk)

    reader = threading.Thread(target=read_until_closed, daemon=True)
    reader.start()
    try:
        proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=slave, text=True, timeout=300)
    finally:
        os.close(slave)  # the reader now gets EIO (or EOF) once it has read everything
        reader.join(timeout=10)
        os.close(master)
    return proc, b"".join(chunks).decode("utf-8", "replace")


def test_several_replays_draw_a_bar_on_a_terminal_and_stdout_stays_json() -> None:
    proc, err = _run_with_a_terminal_stderr("replay", *SESSIONS, "--json")
    assert proc.returncode == 0, err
    lines = proc.stdout.splitlines()
    assert len(lines) == len(SESSIONS)
    assert all(json.loads(line)["verdict"] for line in lines)  # each line is JSON alone
    assert "replay" in err and "file" in err, err


def test_quiet_draws_no_bar_on_a_terminal() -> None:
    proc, err = _run_with_a_terminal_stderr("--quiet", "replay", *SESSIONS, "--json")
    assert proc.returncode == 0, err
    assert len(proc.stdout.splitlines()) == len(SESSIONS)
    assert "file" not in err and "%|" not in err, err


def test_a_piped_stderr_gets_no_bar() -> None:
    proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "replay", *SESSIONS],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "%|" not in proc.stderr and "\r" not in proc.stderr


def test_a_bench_draws_its_bar_and_prints_only_json(tmp_path: Path) -> None:
    proc, err = _run_with_a_terminal_stderr("bench", "replay", "--trials", "2", "--json",
                                            "--out", str(tmp_path))
    assert proc.returncode == 0, err
    assert json.loads(proc.stdout)["repeats"] == 2
    assert "bench replay" in err, err


def test_the_demo_draws_a_bar_over_its_scenarios(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    proc, err = _run_with_a_terminal_stderr(
        "demo", "--scenario", "home", "--scenario", "throw", "--no-video", "--speech", "text",
        "--planner", "rules", "--pointing", "truth", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stdout + err
    assert "-- home" in proc.stdout and "-- throw" in proc.stdout
    assert "%|" not in proc.stdout  # the bar is on stderr only
    assert "demo" in err and "scenario" in err, err


def test_benches_that_report_lines_are_quiet_with_quiet_or_json() -> None:
    from nmm_hri.cli import _progress_lines, build_parser

    assert _progress_lines(build_parser().parse_args(["bench", "voices"])) is not None
    assert _progress_lines(build_parser().parse_args(["bench", "voices", "--quiet"])) is None
    assert _progress_lines(build_parser().parse_args(["-q", "bench", "speech"])) is None
    assert _progress_lines(build_parser().parse_args(["bench", "voices", "--json"])) is None
