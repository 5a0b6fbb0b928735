"""`nmm-hri bench nodes`: the latency the distributed run adds over the single-process run.

Distributed: a router and the six stages as separate processes on loopback (the execution
node with robot "none", so no motion is timed). For each recorded session and repeat, the
bench asks the sensors node to replay it as fast as possible and reads, from the
execution node's result, the time from the moment the last input the decision needed
left the sensors node to the moment the outcome reached the execution node.

Single process: the same stage code in one process: the inputs are fed to a streaming
CommandFuser, and the time from the last input to the verified outcome is measured.

added = distributed - single, per command; reported as p50/p95 in milliseconds.
"""

from __future__ import annotations

import statistics
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from nmm_hri.progress import Bar

DEFAULT_SESSIONS = ("home", "pick_cup", "pick_cup_put_bowl", "pick_cup_pour_bowl_90",
                    "push_plate_near", "pick_and_throw_rubbish")


def _single_process_ms(path: Path, repeats: int) -> list[float]:
    from nmm_hri.fusion.fuser import CommandFuser
    from nmm_hri.messages import PointingRay, Skeleton, Word
    from nmm_hri.nodes.stages import session_items
    from nmm_hri.pipeline import plan_and_verify

    scene, items, _ = session_items(path)
    out = []
    for _ in range(repeats):
        fuser = CommandFuser(scene.objects)
        for _t, kind, msg in items[:-1]:
            if kind == "word":
                assert isinstance(msg, Word)
                fuser.poll(msg.t_start)
                fuser.add_word(msg)
            elif kind == "ray":
                assert isinstance(msg, PointingRay)
                fuser.add_ray(msg)
            elif kind == "skeleton":
                assert isinstance(msg, Skeleton)
                fuser.add_skeleton(msg)
            else:
                fuser.add_selection(msg["object"], msg["t"])
        t0 = time.perf_counter()
        _t, kind, last = items[-1]
        if kind == "word":
            fuser.add_word(last)
        elif kind == "ray":
            fuser.add_ray(last)
        plan_and_verify(fuser.finish(), scene)
        out.append((time.perf_counter() - t0) * 1000.0)
    return out


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def run_nodes_bench(sessions: tuple[str, ...] = DEFAULT_SESSIONS, repeats: int = 5,
                    examples: str | Path = "examples", timeout_s: float = 30.0,
                    rate: float = 4.0) -> dict[str, Any]:
    """Added latency of the distributed run over the single-process run (loopback).

    rate: replay speed (4 = four times real time, so inputs arrive spread out as they do
    live; 0 = all at once, which measures a burst: every queued message is decoded and
    fused after the last one arrives)."""
    from nmm_hri.nodes.bus import Bus
    from nmm_hri.nodes.launch import launch_cluster

    paths = [Path(examples) / f"{name}.json" for name in sessions]
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        raise FileNotFoundError(f"no example sessions at {missing}; run `nmm-hri examples`")
    single = {p.stem: _single_process_ms(p, repeats) for p in paths}
    dist: dict[str, list[float]] = {p.stem: [] for p in paths}
    hops: list[float] = []
    results: dict[int, dict[str, Any]] = {}
    got = threading.Condition()
    with launch_cluster(robot="none", rate=0.0) as cluster:
        if not cluster.wait_ready(timeout_s=60):
            raise RuntimeError(f"the nodes did not start: {cluster.logs}")
        bus = Bus("bench", connect=[cluster.endpoint])

        def on_result(msg: dict[str, Any], meta: Any) -> None:
            with got:
                results[int(msg["run"])] = msg
                got.notify_all()

        bus.subscribe(bus.keys.result, on_result)
        time.sleep(0.3)
        run = 1000
        try:
            rounds = Bar(range(repeats + 1), desc="bench nodes", unit="round")
            for _ in rounds:  # the first round warms caches and is dropped
                for p in paths:
                    run += 1
                    bus.publish(bus.keys.replay_request, {"type": "replay", "session": str(p),
                                                          "run": run, "rate": rate})
                    deadline = time.monotonic() + timeout_s
                    with got:
                        while run not in results and time.monotonic() < deadline:
                            got.wait(0.1)
                    msg = results.get(run)
                    if msg is None:
                        raise RuntimeError(f"no result for {p.name} (run {run}): "
                                           f"{cluster.logs}")
                    if run > 1000 + len(paths) and msg.get("pipeline_latency_s") is not None:
                        dist[p.stem].append(1000.0 * float(msg["pipeline_latency_s"]))
                        hops.append(1000.0 * float(msg["hop_s"]))
        finally:
            bus.close()
    added = [d - statistics.median(single[name]) for name, ds in dist.items() for d in ds]
    all_single = [v for vs in single.values() for v in vs]
    all_dist = [v for vs in dist.values() for v in vs]
    return {
        "added_latency_ms_p50": round(_pct(added, 50), 3),
        "added_latency_ms_p95": round(_pct(added, 95), 3),
        "goal_p95_ms": 10.0,
        "distributed_ms_p50": round(_pct(all_dist, 50), 3),
        "distributed_ms_p95": round(_pct(all_dist, 95), 3),
        "single_process_ms_p50": round(_pct(all_single, 50), 3),
        "single_process_ms_p95": round(_pct(all_single, 95), 3),
        "last_hop_fusion_to_execution_ms_p50": round(_pct(hops, 50), 3),
        "commands": len(all_dist),
        "sessions": list(sessions),
        "repeats": repeats,
        "replay_rate": rate,
        "transport": "zenoh (eclipse-zenoh) over TCP loopback, router + 6 processes",
        "definition": "outcome at the execution node minus when the last input it needed "
                      "left the sensors node; single process: last input -> verified outcome",
    }


def bench_frame_transport(n: int = 100, width: int = 640, height: int = 480) -> dict[str, Any]:
    """One-hop latency of an RGB-D frame (colour + float32 depth, 2.1 MB) over loopback."""
    from nmm_hri.messages import CameraIntrinsics, RGBDFrame
    from nmm_hri.nodes.bus import Bus, run_router
    from nmm_hri.nodes.launch import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    stop = threading.Event()
    router = threading.Thread(target=run_router, args=([endpoint], stop), daemon=True)
    router.start()
    time.sleep(0.3)
    a, b = Bus("bench_a", connect=[endpoint]), Bus("bench_b", connect=[endpoint])
    lat: list[float] = []
    done = threading.Event()

    def on_frame(frame: Any, meta: Any) -> None:
        lat.append((time.perf_counter() - meta.sent) * 1000.0)
        if len(lat) >= n:
            done.set()

    b.subscribe(b.keys.rgbd(), on_frame)
    time.sleep(0.3)
    frame = RGBDFrame(np.zeros((height, width, 3), np.uint8),
                      np.ones((height, width), np.float32),
                      CameraIntrinsics(width, height, 615.0, 615.0, 319.5, 239.5), np.eye(4), 0.0)
    for _ in range(n):
        a.publish(a.keys.rgbd(), frame)
        time.sleep(1 / 30)
    done.wait(10)
    a.close()
    b.close()
    stop.set()
    router.join(5)
    return {"frame_bytes": width * height * 7, "frames": len(lat),
            "one_hop_ms_p50": round(_pct(lat, 50), 3), "one_hop_ms_p95": round(_pct(lat, 95), 3)}


__all__ = ["bench_frame_transport", "run_nodes_bench"]
