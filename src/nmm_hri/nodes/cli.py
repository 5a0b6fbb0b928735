"""`nmm-hri node <stage> --connect <endpoint>`: run one stage (or a Zenoh router)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any

from nmm_hri.nodes.bus import DEFAULT_ENDPOINT, Bus, run_router
from nmm_hri.nodes.keys import STAGES


def add_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri.cli_args import non_negative_float

    p.add_argument("stage", choices=[*STAGES, "router"],
                   help="the stage this process runs, or the Zenoh router")
    p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                   help=f"Zenoh endpoint to connect to (default {DEFAULT_ENDPOINT})")
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on (the router: tcp/0.0.0.0:7447)")
    p.add_argument("--rig", default="default", help="key prefix nmm/<rig>/...")
    p.add_argument("--session", help="sensors: a recorded session to replay")
    p.add_argument("--rate", type=non_negative_float, default=1.0,
                   help="sensors: replay speed (1 = real time, 0 = as fast as possible)")
    p.add_argument("--robot", default="sim",
                   help="execution: sim | none | ur:HOST (real UR3e, twin-checked)")
    p.add_argument("--require", default="ui,speech",
                   help="execution: stages whose loss stops the robot (comma-separated)")
    p.add_argument("--pace", type=non_negative_float, default=1.0,
                   help="execution (sim): simulated seconds per wall second (0 = flat out)")
    p.add_argument("--jsonl", action="store_true", help="ui: one JSON object per line")
    p.add_argument("--live", action="store_true",
                   help="speech, perception: run the real ASR / perception on live audio / "
                        "frames (otherwise recorded words and rays are forwarded)")
    p.add_argument("--asr", default="default", help="speech --live: the ASR backend")


def _kwargs(args: argparse.Namespace) -> dict[str, Any]:
    if args.stage == "sensors":
        return {"session": args.session, "rate": args.rate}
    if args.stage == "execution":
        return {"robot": args.robot, "pace": args.pace,
                "require": tuple(s for s in args.require.split(",") if s)}
    if args.stage == "ui":
        return {"jsonl": args.jsonl}
    if args.stage in ("speech", "perception") and args.live:
        from nmm_hri.nodes.live import live_perceiver, live_transcriber

        if args.stage == "speech":
            return {"transcribe": live_transcriber(args.asr)}
        return {"perceive": live_perceiver()}
    return {}


def main(args: argparse.Namespace) -> int:
    from nmm_hri.nodes.stages import NODES

    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    if args.stage == "router":
        listen = args.listen or ["tcp/127.0.0.1:7447"]
        print(f"[router] listening on {', '.join(listen)}", file=sys.stderr, flush=True)
        run_router(listen, stop)
        return 0
    connect = args.connect or ([] if args.listen else [DEFAULT_ENDPOINT])
    bus = Bus(args.stage, connect=connect, listen=args.listen or (), rig=args.rig)
    node = NODES[args.stage](bus, **_kwargs(args)).start()
    runner = threading.Thread(target=node.run_forever, daemon=True)
    runner.start()
    stop.wait()
    node.close()
    return 0


def cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nmm-hri node")
    add_arguments(parser)
    return main(parser.parse_args(argv))
