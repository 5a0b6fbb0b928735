"""`doctor` on a machine without hardware; the simulated twin's dry run (real sim)."""

from __future__ import annotations

import argparse
import importlib.util
import json

import pytest

from nmm_hri import doctor
from nmm_hri.robot.kinematics import Q_HOME


def test_doctor_exits_0_here_and_reports_json(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    doctor.add_arguments(parser)
    assert doctor.main(parser.parse_args(["--json", "--robot", "127.0.0.1",
                                          "--timeout", "0.2"])) == 0
    report = json.loads(capsys.readouterr().out)
    names = {c["name"]: c for c in report["checks"]}
    assert names["numpy"]["status"] == "ok"
    assert names["127.0.0.1:30004"]["status"] == "missing"  # no controller here
    assert "enable remote control" in names["127.0.0.1:30004"]["fix"]
    assert all(c["fix"] for c in report["checks"] if c["status"] == "missing")
    if importlib.util.find_spec("pyrealsense2"):
        assert names["RealSense"]["status"] == "none"


def test_doctor_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    assert doctor.cli([]) == 0
    out = capsys.readouterr().out
    assert "packages [hardware]" in out and "robot" in out


def test_twin_dry_run_passes_a_good_program_and_refuses_a_colliding_one() -> None:
    pytest.importorskip("mujoco")
    from nmm_hri.execute.twin import dry_run_in_twin
    from nmm_hri.pipeline import interpret
    from nmm_hri.session import load_session

    s = load_session("examples/pick_cup.json")
    o = interpret(s.words, s.rays, s.scene, skeletons=s.skeletons, taps=s.taps)
    assert o.verified is not None
    good = dry_run_in_twin(o.verified, Q_HOME, s.scene)
    assert good.ok, good.reason
    assert good.result is not None and good.result.steps[0].message == "holding cup_red"
    # the real arm's joints put the wrist down on the table: the twin must refuse
    low = list(Q_HOME)
    low[1] += 0.9
    bad = dry_run_in_twin(o.verified, low, s.scene)
    assert not bad.ok and "twin" in bad.reason
