"""`nmm-hri replay --check` exits 1 when a session's result differs from its `expect`, and
`-` reads the session from standard input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "pick_cup.json"


def _replay(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nmm_hri.cli", "replay", *args, "--json"],
                          input=stdin, capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_check_passes_a_session_that_does_what_it_expects() -> None:
    proc = _replay(str(EXAMPLE), "--check")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["expect_matched"] is True


def test_check_fails_a_session_whose_result_differs(tmp_path: Path) -> None:
    session = json.loads(EXAMPLE.read_text())
    session["expect"]["objects"] = ["cup_blue"]  # it picks the red cup
    path = tmp_path / "wrong_expect.json"
    path.write_text(json.dumps(session))
    proc = _replay(str(path), "--check")
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["expect_matched"] is False
    assert _replay(str(path)).returncode == 0  # without --check the result is only reported


def test_a_dash_reads_the_session_from_standard_input() -> None:
    proc = _replay("-", "--check", stdin=EXAMPLE.read_text())
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["verdict"] == "ok"
    bad = _replay("-", stdin="{not json")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr
