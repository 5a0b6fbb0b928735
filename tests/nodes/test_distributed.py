"""The stages as separate processes over Zenoh on loopback (real zenoh, real processes)."""

from __future__ import annotations

import time
from typing import Any

import pytest

pytest.importorskip("zenoh")
pytest.importorskip("mujoco")

from nmm_hri.nodes.launch import launch_cluster  # noqa: E402
from nmm_hri.pipeline import interpret  # noqa: E402
from nmm_hri.session import load_session  # noqa: E402

POUR = "examples/pick_cup_pour_bowl_90.json"


def _single_process_program(path: str) -> Any:
    s = load_session(path)
    o = interpret(s.words, s.rays, s.scene, skeletons=s.skeletons, taps=s.taps)
    return o.to_json()["program"]


def test_a_paper_scenario_completes_across_processes() -> None:
    with launch_cluster(session=POUR, rate=0.0, pace=0.0) as cluster:
        assert cluster.wait_ready(timeout_s=60), cluster.logs
        outcome = cluster.wait_ui(lambda e: e.get("event") == "outcome", 30)
        result = cluster.wait_ui(lambda e: e.get("event") == "result", 60)
    assert outcome is not None and outcome["verdict"] == "ok", cluster.logs
    assert outcome["program"] == _single_process_program(POUR)
    assert outcome["heard"].startswith("pick")
    assert result is not None, cluster.logs
    assert result["status"] == "succeeded", result
    assert [s["skill"] for s in result["execution"]["steps"]] == ["pick", "pour"]
    assert result["pipeline_latency_s"] is not None  # how long: `nmm-hri bench nodes`


def test_killing_a_node_mid_command_stops_the_robot_and_is_reported() -> None:
    # the simulated arm runs in real time here so the command is still running when killed
    with launch_cluster(session=POUR, rate=0.0, pace=1.0) as cluster:
        assert cluster.wait_ready(timeout_s=60), cluster.logs
        step = cluster.wait_ui(lambda e: e.get("event") == "step", 30)
        assert step is not None, cluster.logs
        time.sleep(0.8)  # the arm is moving towards the cup
        cluster.kill("speech")
        result = cluster.wait_ui(lambda e: e.get("event") == "result", 20)
        lost = cluster.wait_ui(lambda e: e.get("event") == "node_lost"
                               and e["stage"] == "speech", 5)
        reports = cluster.wait_ui(lambda e: e.get("event") == "report" and e.get("lost") ==
                                  "speech" and e.get("stage") == "fusion", 5)
        # and the ui reports the execution node itself going away
        cluster.kill("execution")
        lost_exec = cluster.wait_ui(lambda e: e.get("event") == "node_lost"
                                    and e["stage"] == "execution", 5)
    assert result is not None, cluster.logs
    assert result["status"] == "stopped", result
    assert "speech node disappeared" in result["message"]
    assert result["robot_still"] is True
    assert len(result["execution"]["steps"]) == 1  # aborted in the first step (pick)
    assert lost is not None and reports is not None
    assert lost_exec is not None
