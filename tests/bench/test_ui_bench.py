"""`nmm-hri bench ui`: the frame rate the browser tests no longer assert is measured here."""

from __future__ import annotations

import importlib.util

import pytest

from nmm_hri.cli import BENCHES, build_parser


def test_bench_ui_is_a_bench_command() -> None:
    assert "ui" in BENCHES
    args = build_parser().parse_args(["bench", "ui", "--json"])
    assert args.name == "ui"


def test_ui_bench_counts_frames_at_rest_and_during_a_pick_and_place() -> None:
    missing = [m for m in ("fastapi", "uvicorn", "websockets", "mujoco", "PIL")
               if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"the web interface needs {', '.join(missing)}")
    from nmm_hri.bench.ui import GOAL_FPS, run_ui_bench

    result = run_ui_bench(browser=False, rest_s=0.5, time_scale=4.0, stop_trials=2)
    assert result["page"].startswith("not measured")
    assert result["at_rest"]["frames_ws"] > 0
    motion = result["pick_and_place"]
    assert motion["status"] == "succeeded", motion
    assert motion["frames_ws"] > 0 and motion["wall_s"] > 0
    assert result["measured_at"] == "websocket client"
    assert result["fps_during_motion"] == motion["fps_ws"]
    # a figure with its goal, never a pass/fail of the test
    assert result["meets_goal"] == (motion["fps_ws"] >= GOAL_FPS)
    # STOP mid-motion, twice: the server's report of the time to standstill
    stop = result["stop"]
    assert stop["n"] == 2 and len(stop["latency_ms"]) == 2
    assert all(ms >= 0 for ms in stop["latency_ms"])
    assert stop["latency_ms_p95"] == max(stop["latency_ms"])
    assert stop["meets_goal"] == (stop["latency_ms_p95"] <= stop["goal_p95_ms"])
