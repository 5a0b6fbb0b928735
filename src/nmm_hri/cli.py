"""The `nmm-hri` command line: demo, replay, bench, schema, examples."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nmm_hri.errors import NmmHriError


def _print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=2, default=str))


def cmd_replay(args: argparse.Namespace) -> int:
    from nmm_hri.pipeline import interpret
    from nmm_hri.session import load_session

    session = load_session(args.session)
    scene, rays, skeletons = session.scene, session.rays, session.skeletons
    if session.model.frames and not args.no_perception:
        from nmm_hri.perception.integration import perceive_recording

        scene, rays, skeletons = perceive_recording(session.frames,
                                                    holding=session.scene.holding)
    outcome = interpret(session.words, rays, scene, skeletons=skeletons, taps=session.taps)
    result = outcome.to_json()
    if args.json:
        _print_json(result)
        return 0
    print(f"heard:    {' '.join(result['transcript'])}")
    for i, sub in enumerate(result["sequence"], 1):
        print(f"C{i}:       {sub['action']} {sub['object'] or '-'}"
              f"{' ' + json.dumps(sub['metric']) if sub['metric'] else ''}")
    if result["program"]:
        for step in result["program"]:
            args_text = ", ".join(f"{k}={v}" for k, v in step.items() if k != "skill")
            print(f"program:  {step['skill']}({args_text})")
    print(f"verdict:  {result['verdict']}: {result['reason']}")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    from nmm_hri.session import json_schema

    _print_json(json_schema())
    return 0


def cmd_examples(args: argparse.Namespace) -> int:
    from nmm_hri.session.examples import write_examples

    paths = write_examples(Path(args.out))
    print(f"wrote {len(paths)} example sessions to {args.out}")
    return 0


def cmd_journal(args: argparse.Namespace) -> int:
    from nmm_hri.journal import Journal, export_jsonl

    path = Path(args.path)
    if not path.exists():
        print(f"nmm-hri: error: no journal at {path}", file=sys.stderr)
        return 2
    with Journal(path) as journal:
        if args.action == "export":
            out = Path(args.out or path.with_suffix(".jsonl"))
            n = export_jsonl(journal, out)
            print(f"exported {n} records to {out}")
            return 0
        for rec in journal.records(kind=args.kind):
            t = "-" if rec.session_t is None else f"{rec.session_t:8.2f}"
            stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(rec.wall_time))
            print(f"{rec.id:6d}  {stamp}  t={t}  {rec.kind:<13} "
                  f"{json.dumps(rec.payload)[:120]}")
    return 0


def _write_results(out: Path, name: str, result: dict[str, Any]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.json"
    data: dict[str, Any] = {}
    if path.exists():
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError:
            data = {}
    data[name] = {"measured_at": time.strftime("%Y-%m-%dT%H:%M:%S"), **result}
    path.write_text(json.dumps(data, indent=2, default=str))
    return path


def _bench_fusion(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.core import bench_clutter

    trials = args.trials or 1000
    return {
        "clutter_six_cups_2m_3deg": bench_clutter(trials, seed=args.seed),
        "clutter_six_cups_2m_3deg_offset_2deg": bench_clutter(
            max(100, trials // 4), seed=args.seed, offset_deg=2.0),
    }


def _bench_replay(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.core import bench_replay

    return bench_replay(subcommands=20, repeats=args.trials or 30)


def _bench_skills(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.skills import run_skill_bench

    result: dict[str, Any] = run_skill_bench(trials=args.trials or 20, seed=args.seed)
    return result


def _bench_speech(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.speech import run_speech_bench

    # the whole held-out part (156 items); --trials N: N of them, evenly spread
    result: dict[str, Any] = run_speech_bench(limit=args.trials or None)
    return result


def _bench_planner(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.planner import run_planner_bench

    result: dict[str, Any] = run_planner_bench(
        tuple(args.backends.split(",")), n=args.trials or 320, seed=args.seed,
        cache_dir=args.cache_dir, openai={"base_url": args.base_url} if args.base_url else None)
    return result


def _bench_perception(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.perception import run_perception_bench

    result: dict[str, Any] = run_perception_bench(trials=args.trials or 200, seed=args.seed)
    return result


def _bench_safety(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.safety import run_safety_bench

    result: dict[str, Any] = run_safety_bench(seed=args.seed)
    return result


def _bench_nodes(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.nodes import run_nodes_bench

    result: dict[str, Any] = run_nodes_bench(repeats=args.trials or 5)
    return result


def _bench_paper(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.paper.run import run_paper_bench

    folder = Path(args.out) / "paper"
    results = run_paper_bench(folder, quick=args.quick, seed=args.seed)
    if not args.json:
        print(f"report: {folder / 'report.md'}", file=sys.stderr)
    headline: dict[str, Any] = results["headline"]
    return headline


BENCHES: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {
    "fusion": _bench_fusion,
    "replay": _bench_replay,
    "skills": _bench_skills,
    "speech": _bench_speech,
    "perception": _bench_perception,
    "planner": _bench_planner,
    "safety": _bench_safety,
    "nodes": _bench_nodes,
    "paper": _bench_paper,
}


def cmd_bench(args: argparse.Namespace) -> int:
    names = list(BENCHES) if args.name == "all" else [args.name]
    out = Path(args.out)
    combined: dict[str, Any] = {}
    for name in names:
        try:
            result = BENCHES[name](args)
        except ImportError as exc:
            result = {"error": f"not available: {exc}"}
        combined[name] = result
        path = _write_results(out, name, result)
        if not args.json:
            print(f"{name}: written to {path}")
    _print_json(combined[names[0]] if len(names) == 1 else combined)
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    from nmm_hri.doctor import main as doctor_main

    return doctor_main(args)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from nmm_hri.sensors.calibration import main as calibrate_main

    return calibrate_main(args)


def cmd_node(args: argparse.Namespace) -> int:
    from nmm_hri.nodes.cli import main as node_main

    return node_main(args)


def cmd_serve(args: argparse.Namespace) -> int:
    from nmm_hri.ui.server import serve

    return serve(args)


def cmd_demo(args: argparse.Namespace) -> int:
    from nmm_hri.demo import run_demo

    ok: bool = run_demo(Path(args.out), scenarios=args.scenario, video=not args.no_video,
                        speech=args.speech, planner=args.planner, pointing=args.pointing)
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nmm-hri",
        description="Speak and point; a robot arm does what you meant, after verification.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="run the paper's scenarios in the simulated scene")
    p.add_argument("--out", default="out/demo", help="folder for the video and JSON log")
    p.add_argument("--scenario", action="append", help="run only this scenario (repeatable)")
    p.add_argument("--no-video", action="store_true", help="skip rendering the video")
    p.add_argument("--speech", choices=["auto", "asr", "text"], default="auto",
                   help="asr: a synthesised voice through the real ASR; text: scripted words")
    p.add_argument("--planner", choices=["auto", "local", "rules"], default="auto",
                   help="local: the bundled language model; rules: the rule compiler")
    p.add_argument("--pointing", choices=["auto", "perception", "truth"], default="auto",
                   help="perception: MediaPipe on rendered frames; truth: the simulator's arm")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("replay", help="replay a session file through the pipeline")
    p.add_argument("session", help="a session JSON file (docs/session-format.md)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-perception", action="store_true",
                   help="use the recorded scene and rays even when the session has frames")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("bench", help="run a benchmark; prints numbers, writes results.json")
    p.add_argument("name", choices=[*BENCHES, "all"])
    p.add_argument("--trials", type=int, default=0, help="trials (0: the benchmark's default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print only the JSON result")
    p.add_argument("--out", default="out/bench", help="folder for results.json")
    p.add_argument("--quick", action="store_true", help="paper: a run under 10 minutes")
    p.add_argument("--backends", default="rules,local", help="planner: backends to compare")
    p.add_argument("--base-url", help="planner: an OpenAI-compatible endpoint to include")
    p.add_argument("--cache-dir", default="out/llm-cache", help="planner: reply cache")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("journal", help="list or export a session journal")
    p.add_argument("action", choices=["list", "export"])
    p.add_argument("path", help="the journal file (SQLite)")
    p.add_argument("--kind", help="only records of this kind")
    p.add_argument("--out", help="export: the JSON Lines file to write")
    p.set_defaults(func=cmd_journal)

    from nmm_hri import doctor
    from nmm_hri.nodes import cli as node_cli
    from nmm_hri.sensors import calibration
    from nmm_hri.ui.server import add_serve_arguments  # imports no fastapi

    p = sub.add_parser("serve", help="web interface: live view, tap-to-point, confirm, STOP")
    add_serve_arguments(p)
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("doctor", help="what hardware, models and extras this machine has")
    doctor.add_arguments(p)
    p.set_defaults(func=cmd_doctor)
    p = sub.add_parser("calibrate", help="camera-to-base transform from a ChArUco board")
    calibration.add_arguments(p)
    p.set_defaults(func=cmd_calibrate)
    p = sub.add_parser("node", help="run one stage (or a router) as a Zenoh node")
    node_cli.add_arguments(p)
    p.set_defaults(func=cmd_node)

    p = sub.add_parser("schema", help="print the session file JSON Schema")
    p.set_defaults(func=cmd_schema)

    p = sub.add_parser("examples", help="regenerate the example sessions")
    p.add_argument("--out", default="examples")
    p.set_defaults(func=cmd_examples)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code: int = args.func(args)
    except NmmHriError as exc:
        print(f"nmm-hri: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
