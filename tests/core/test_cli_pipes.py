"""Output piped to a reader that goes away (`nmm-hri schema | head -1`) ends quietly."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _into_a_closed_pipe(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the CLI with stdout a pipe whose reader has already gone: the first write fails."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args], stdout=write,
                              stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120)
    finally:
        os.close(write)


@pytest.mark.parametrize("args", [("schema",), ("--help",), ("replay", "--help"),
                                  ("replay", "examples/pick_cup.json"),
                                  ("replay", "examples/pick_cup.json", "--json")])
def test_a_broken_pipe_is_not_a_traceback(args: tuple[str, ...]) -> None:
    proc = _into_a_closed_pipe(*args)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
    assert proc.stderr == ""
    if "--help" in args:  # argparse itself swallows the write error and exits 0
        assert proc.returncode in (0, 141)
    else:
        assert proc.returncode == 141  # as a process that SIGPIPE ended (128 + 13)


def test_head_reads_the_first_line_and_the_rest_is_dropped_quietly() -> None:
    proc = subprocess.run(f"{sys.executable} -m nmm_hri.cli schema | head -1", shell=True,
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.stdout == "{\n" and proc.stderr == ""
