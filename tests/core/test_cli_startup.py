"""Fast start: the command line imports heavy libraries only where a command needs them.

What is checked is which modules a fresh interpreter has imported (sys.modules), never how
long it took: the timings are `nmm-hri bench cli`'s job.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# libraries that cost tens to hundreds of milliseconds each to import
HEAVY = ("numpy", "scipy", "mujoco", "fastapi", "uvicorn", "cv2", "tqdm", "zenoh",
         "faster_whisper", "llama_cpp", "mediapipe", "pydantic", "importlib.metadata")
# the project's own heavy parts
HEAVY_OWN = ("nmm_hri.pipeline", "nmm_hri.ui", "nmm_hri.nodes.bus", "nmm_hri.sim.world",
             "nmm_hri.doctor", "nmm_hri.sensors.calibration")


def _imported_after(code: str) -> set[str]:
    """The modules of HEAVY + HEAVY_OWN that a fresh interpreter has after `code`."""
    probe = (f"{code}\nimport json, sys\n"
             f"print(json.dumps(sorted(m for m in {HEAVY + HEAVY_OWN!r} if m in sys.modules)))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_building_the_parser_imports_nothing_heavy() -> None:
    imported = _imported_after("from nmm_hri.cli import build_parser\n"
                               "build_parser().parse_args(['schema'])")
    assert imported == set(), imported


def test_help_imports_nothing_heavy() -> None:
    imported = _imported_after(
        "import contextlib, io\nfrom nmm_hri.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    main(['--help'])")
    assert imported == set(), imported


def test_replay_imports_only_what_replay_needs() -> None:
    imported = _imported_after(
        "import contextlib, io\nfrom nmm_hri.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['replay', 'examples/pick_cup.json', '--json']) == 0")
    # the pipeline, numpy and pydantic are the replay's own work; nothing else
    assert imported <= {"nmm_hri.pipeline", "numpy", "pydantic", "importlib.metadata"}, imported
    assert "nmm_hri.pipeline" in imported  # the probe really replayed


@pytest.mark.parametrize(("command", "module"), [
    ("serve", "nmm_hri.ui"), ("doctor", "nmm_hri.doctor"),
    ("node", "nmm_hri.nodes.bus"), ("calibrate", "nmm_hri.sensors.calibration")])
def test_a_lazy_sub_command_loads_its_options_when_used(command: str, module: str) -> None:
    """`nmm-hri serve --help` still shows serve's own options: the lazy parser loaded them."""
    proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", command, "--help"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "--verbose" in proc.stdout and "--quiet" in proc.stdout
    own = {"serve": "--port", "doctor": "--strict", "node": "--connect",
           "calibrate": "--square-m"}[command]
    assert own in proc.stdout, proc.stdout
    assert module in _imported_after(
        "import contextlib, io\nfrom nmm_hri.cli import build_parser\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        f"    build_parser().parse_args([{command!r}, '--help'])")


def test_bench_cli_reports_both_commands_against_their_goals(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "bench", "cli", "--trials",
                           "1", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)  # stdout is the JSON alone
    assert result["trials"] == 1
    for name, goal in (("help", 150.0), ("replay", 400.0)):
        assert result[f"{name}_ms_median"] > 0
        assert result[f"{name}_goal_ms"] == goal
        assert isinstance(result[f"{name}_meets_goal"], bool)
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["cli"]["help_ms_median"] == result["help_ms_median"]
