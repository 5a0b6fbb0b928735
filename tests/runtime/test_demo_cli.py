"""The main job, through its command line, on one causal scenario (the demo runs all)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")


def test_demo_runs_a_scenario_and_judges_it_from_physics(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "nmm_hri.cli", "demo", "--out", str(tmp_path),
         "--scenario", "pick_cup_pour_bowl_90", "--speech", "text", "--pointing", "truth",
         "--planner", "rules"],
        capture_output=True, text=True, timeout=600, env={"MUJOCO_GL": "egl", **os.environ})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    log = json.loads((tmp_path / "demo.json").read_text())
    (result,) = log["scenarios"]
    assert result["judged_ok"] and result["chosen"] == ["cup_red", "bowl_green"]
    assert any("water spheres from cup_red landed in bowl_green" in c for c in result["checks"])
    assert log["stages"]["planner"] == "rules"
    video = list(tmp_path.glob("demo.*[4f]"))
    assert video and video[0].stat().st_size > 10_000


def test_an_unknown_scenario_is_a_clear_error(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "demo", "--out", str(tmp_path),
                           "--scenario", "juggle"], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "scenarios are:" in (proc.stdout + proc.stderr)
