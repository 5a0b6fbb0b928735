"""The `nmm-hri` command line: demo, replay, bench, schema, examples."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nmm_hri import __version__, progress
from nmm_hri.cli_args import HelpFormatter, non_negative_int
from nmm_hri.cli_lazy import LazyParser
from nmm_hri.errors import NmmHriError


def _print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=2, default=str))


def _replay_one(path: str, args: argparse.Namespace, planner: Any) -> tuple[dict[str, Any], bool]:
    """One session through the pipeline: (the JSON result, whether it matches its expect)."""
    from nmm_hri.pipeline import interpret
    from nmm_hri.session import load_session
    from nmm_hri.session.format import loads_session

    session = loads_session(sys.stdin.read()) if path == "-" else load_session(path)
    scene, rays, skeletons = session.scene, session.rays, session.skeletons
    if session.model.frames and not args.no_perception:
        from nmm_hri.perception.integration import perceive_recording

        scene, rays, skeletons = perceive_recording(session.frames,
                                                    holding=session.scene.holding)
    outcome = interpret(session.words, rays, scene, skeletons=skeletons, taps=session.taps,
                        planner=planner)
    result = outcome.to_json()
    expect = session.model.expect
    matches = True
    if expect is not None:
        matches = result["verdict"] == expect.verdict
        if matches and expect.program is not None and result["program"] is not None:
            matches = [s["skill"] for s in result["program"]] == [
                s.get("skill") for s in expect.program]
        if matches and expect.objects is not None:
            matches = [s["object"] for s in result["sequence"]] == expect.objects
        result["expect_matched"] = matches
    return result, matches


def _replay_report(path: str, result: dict[str, Any], args: argparse.Namespace,
                   several: bool) -> tuple[list[str], list[str]]:
    """What replay prints for one session: (standard output lines, standard error lines).
    Warnings (what nothing in the command used) go to standard error, so --json output
    stays one JSON document."""
    warnings = []
    if result["ignored_words"]:  # said, but nothing in the command used them
        warnings.append(f"unused:   {', '.join(result['ignored_words'])}")
    for tap in result["ignored_taps"]:  # tapped, but no pronoun took the tap
        warnings.append(f"unused:   the tap on {tap['object']} at t={tap['t']:.2f} s")
    if args.json:
        # several files: one JSON object per line; one file: indented as before
        return ([json.dumps(result, default=str) if several
                 else json.dumps(result, indent=2, default=str)], warnings)
    lines = [f"== {path}"] if several else []
    lines.append(f"heard:    {' '.join(result['transcript'])}")
    for i, sub in enumerate(result["sequence"], 1):
        lines.append(f"C{i}:       {sub['action']} {sub['object'] or '-'}"
                     f"{' ' + json.dumps(sub['metric']) if sub['metric'] else ''}")
    for step in result["program"] or ():
        args_text = ", ".join(f"{k}={v}" for k, v in step.items() if k != "skill")
        lines.append(f"program:  {step['skill']}({args_text})")
    lines.append(f"verdict:  {result['verdict']}: {result['reason']}")
    if result.get("read_back"):
        lines.append(f"ask:      {result['read_back']}")
    if "expect_matched" in result and args.check:
        lines.append(f"expect:   {'matched' if result['expect_matched'] else 'DIFFERS'}")
    return lines, warnings


def cmd_replay(args: argparse.Namespace) -> int:
    planner = None
    if args.planner != "rules":
        from nmm_hri.system import active_config, make_planner

        planner = make_planner(args.planner, active_config().data)  # the user's prompt
    all_match = True
    several = len(args.session) > 1
    # a bar only for several files (one file is over in milliseconds)
    files = progress.Bar(args.session, desc="replay", unit="file", show=several)
    for path in files:
        result, matches = _replay_one(path, args, planner)
        all_match &= matches
        out, err = _replay_report(path, result, args, several)
        for line in out:
            files.write(line)
        for line in err:
            files.write(line, stream=sys.stderr)
    return 1 if args.check and not all_match else 0


def cmd_corpus(args: argparse.Namespace) -> int:
    from nmm_hri.bench.language import build_corpus

    source = Path(args.source)
    parts = sorted(source.glob("*.jsonl"))
    if not parts:
        print(f"nmm-hri: error: no *.jsonl corpus files in {source}", file=sys.stderr)
        return 2
    for part in parts:
        paths = build_corpus(part, source / "sessions" / part.stem)
        print(f"{part.name}: {len(paths)} sessions in {source / 'sessions' / part.stem}")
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
    with Journal(path, create=False) as journal:  # never creates or changes the file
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


def _progress_lines(args: argparse.Namespace) -> Callable[[str], None] | None:
    """For benches that report progress as lines on stderr: off with --json or --quiet."""
    if args.json or getattr(args, "quiet", False):
        return None
    return lambda line: print(line, file=sys.stderr)


def _bench_speech(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.speech import run_speech_bench

    if args.real:
        # real recorded voices decoded against their grammar (--trials N: N recordings,
        # --noise-trials M: M of them at each SNR)
        from nmm_hri.bench.speech_real import run_real_bench

        return {"real": run_real_bench(args.real, part=args.part, limit=args.trials or None,
                                       noise_limit=args.noise_trials or None,
                                       seed=args.seed, progress=_progress_lines(args))}
    # the whole held-out part (156 items); --trials N: N of them, evenly spread
    result: dict[str, Any] = run_speech_bench(limit=args.trials or None,
                                              progress=_progress_lines(args))
    return result


def _bench_voices(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.voices import run_voices_bench

    # --trials N: items per voice (default 6); --part: tune or heldout voices (all: both)
    parts = ("tune", "heldout") if args.part == "all" else (args.part,)
    return {part: run_voices_bench(part=part, per_voice=args.trials or 6, seed=args.seed,
                                   planner_name=args.planner or "rules",
                                   progress=_progress_lines(args))
            for part in parts}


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

    result: dict[str, Any] = run_safety_bench(seed=args.seed, log=_progress_lines(args))
    return result


def _bench_nodes(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.nodes import run_nodes_bench

    result: dict[str, Any] = run_nodes_bench(repeats=args.trials or 5)
    return result


def _bench_cli(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.cli import run_cli_bench

    # whole-process wall time of `nmm-hri --help` and of one replay (median of --trials)
    return run_cli_bench(trials=args.trials or 5)


def _bench_ui(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.ui import run_ui_bench

    # frames/s reaching a page of `nmm-hri serve`, at rest and during a pick and place;
    # STOP to standstill over --trials motions (default 10)
    return run_ui_bench(stop_trials=args.trials or 10)


def _bench_language(args: argparse.Namespace) -> dict[str, Any]:
    from nmm_hri.bench.language import CORPUS_DIR, run_language_bench

    corpus = Path(args.corpus) if args.corpus else CORPUS_DIR / "sessions" / "tune"
    return run_language_bench(corpus, args.planner or "local",
                              limit=args.trials or None)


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
    "voices": _bench_voices,
    "perception": _bench_perception,
    "planner": _bench_planner,
    "safety": _bench_safety,
    "nodes": _bench_nodes,
    "ui": _bench_ui,
    "language": _bench_language,
    "paper": _bench_paper,
    "cli": _bench_cli,
}


def cmd_bench(args: argparse.Namespace) -> int:
    names = list(BENCHES) if args.name == "all" else [args.name]
    out = Path(args.out)
    combined: dict[str, Any] = {}
    # `bench all`: a bar over the benches; each long bench draws its own as well
    benches = progress.Bar(names, desc="bench all", unit="bench", show=len(names) > 1)
    for name in benches:
        try:
            result = BENCHES[name](args)
        except ImportError as exc:
            result = {"error": f"not available: {exc}"}
        combined[name] = result
        path = _write_results(out, name, result)
        if not args.json:
            benches.write(f"{name}: written to {path}")
    _print_json(combined[names[0]] if len(names) == 1 else combined)
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    from nmm_hri.doctor import main as doctor_main

    return doctor_main(args)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from nmm_hri.calibrate import main as calibrate_main

    return calibrate_main(args)


def cmd_node(args: argparse.Namespace) -> int:
    from nmm_hri.nodes.cli import main as node_main

    return node_main(args)


def cmd_serve(args: argparse.Namespace) -> int:
    from nmm_hri.ui.server import serve

    return serve(args)


def cmd_demo(args: argparse.Namespace) -> int:
    from nmm_hri.demo import run_demo
    from nmm_hri.system import active_config

    ok: bool = run_demo(Path(args.out), scenarios=args.scenario, video=not args.no_video,
                        speech=args.speech or active_config().speech, planner=args.planner,
                        pointing=args.pointing)
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nmm-hri",
        description="Speak and point; a robot arm does what you meant, after verification.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help=VERBOSE_HELP)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    _add_data_file_options(parser, default=None)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=LazyParser)

    p = sub.add_parser("demo", help="run the paper's scenarios in the simulated scene")
    p.add_argument("--out", default="out/demo", help="folder for the video and JSON log")
    p.add_argument("--scenario", action="append", help="run only this scenario (repeatable)")
    p.add_argument("--no-video", action="store_true", help="skip rendering the video")
    p.add_argument("--speech", choices=["auto", "asr", "text"], default=None,
                   help="asr: a synthesised voice through the real ASR; text: scripted words "
                        "(default: the config file's speech, else auto)")
    p.add_argument("--planner", choices=["auto", "local", "rules"], default="auto",
                   help="local: the bundled language model; rules: the rule compiler")
    p.add_argument("--pointing", choices=["auto", "perception", "truth"], default="auto",
                   help="perception: MediaPipe on rendered frames; truth: the simulator's arm")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("replay", help="replay a session file through the pipeline")
    p.add_argument("session", nargs="+",
                   help="session JSON files (docs/session-format.md); - reads standard input")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (one per line for several files)")
    p.add_argument("--planner", choices=["rules", "local", "openai"], default="rules",
                   help="the planner that compiles the fused command")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when a result differs from the session's expect")
    p.add_argument("--no-perception", action="store_true",
                   help="use the recorded scene and rays even when the session has frames")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("corpus", help="build the language corpus' session files",
                       description="Compile each hand-written corpus file (*.jsonl) into a "
                                   "folder of session files with expect.")
    p.add_argument("action", choices=["build"], help="build: write sessions/<part>/ per file")
    p.add_argument("--source", default="corpus/language",
                   help="folder with the *.jsonl files and scenes.json")
    p.set_defaults(func=cmd_corpus)

    p = sub.add_parser("bench", help="run a benchmark; prints numbers, writes results.json")
    p.add_argument("name", choices=[*BENCHES, "all"], help="the benchmark to run")
    p.add_argument("--trials", type=non_negative_int, default=0,
                   help="trials (0: the benchmark's own number)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random layouts and trials")
    p.add_argument("--json", action="store_true", help="print only the JSON result")
    p.add_argument("--out", default="out/bench", help="folder for results.json")
    p.add_argument("--quick", action="store_true", help="paper: a run under 10 minutes")
    p.add_argument("--backends", default="rules,local", help="planner: backends to compare")
    p.add_argument("--base-url", help="planner: an OpenAI-compatible endpoint to include")
    p.add_argument("--cache-dir", default="out/llm-cache", help="planner: reply cache")
    p.add_argument("--planner", choices=["rules", "local", "openai"], default=None,
                   help="language: the planner to score (default local, the embedded default)")
    p.add_argument("--corpus", default=None,
                   help="language: a folder of session files with expect "
                        "(default corpus/language/sessions/tune)")
    p.add_argument("--real", metavar="DIR", default=None,
                   help="speech: real recordings in the speech-to-intent layout (clean/, "
                        "label.json, a grammar *.yaml, noise_*.flac), decoded clean and in "
                        "noise at 6-24 dB, instead of the synthetic corpus")
    p.add_argument("--part", choices=["all", "tune", "heldout"], default="all",
                   help="speech --real: which half of the folder (split by file name hash); "
                        "voices: tune or held-out voices and texts (all: both)")
    p.add_argument("--noise-trials", type=non_negative_int, default=0,
                   help="speech --real: recordings mixed at each SNR (0: all of them)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("journal", help="list or export a session journal")
    p.add_argument("action", choices=["list", "export"],
                   help="list: print the records; export: write them as JSON Lines")
    p.add_argument("path", help="the journal file (SQLite)")
    p.add_argument("--kind", help="only records of this kind")
    p.add_argument("--out", help="export: the JSON Lines file to write")
    p.set_defaults(func=cmd_journal)

    # these four define their options in heavy modules: imported only when used (cli_lazy)
    p = sub.add_parser("serve", help="web interface: live view, tap-to-point, confirm, STOP",
                       populate=_serve_arguments)
    p.set_defaults(func=cmd_serve)
    p = sub.add_parser("doctor", help="what hardware, models and extras this machine has",
                       populate=_doctor_arguments)
    p.set_defaults(func=cmd_doctor)
    p = sub.add_parser("calibrate", help="camera-to-base transform from a ChArUco board",
                       populate=_calibrate_arguments)
    p.set_defaults(func=cmd_calibrate)
    p = sub.add_parser("node", help="run one stage (or a router) as a Zenoh node",
                       populate=_node_arguments)
    p.set_defaults(func=cmd_node)

    p = sub.add_parser("schema", help="print the session file JSON Schema")
    p.set_defaults(func=cmd_schema)

    p = sub.add_parser("examples", help="regenerate the example sessions")
    p.add_argument("--out", default="examples", help="folder to write the sessions into")
    p.set_defaults(func=cmd_examples)
    _finish_sub_commands(sub)
    return parser


def _serve_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri.ui.server import add_serve_arguments  # imports no fastapi

    add_serve_arguments(p)


def _doctor_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri import doctor

    doctor.add_arguments(p)


def _calibrate_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri import calibrate

    calibrate.add_arguments(p)


def _node_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri.nodes import cli as node_cli

    node_cli.add_arguments(p)


VERBOSE_HELP = "say more (the MuJoCo GL backend chosen); -vv: debug"
QUIET_HELP = ("no progress bars (they are drawn on standard error, and only when it is a "
              "terminal)")


def _finish_sub_commands(sub: Any) -> None:
    """What every sub-command gets: a description line (its one-line help unless it has
    its own), defaults shown in --help, and -v / --verbose after the sub-command too."""
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name, p in sub.choices.items():
        p.formatter_class = HelpFormatter
        if not p.description and helps.get(name):
            text = str(helps[name])
            p.description = text[0].upper() + text[1:] + ("" if text.endswith(".") else ".")
        if isinstance(p, LazyParser):
            p.when_populated(_add_global_options)
        else:
            _add_global_options(p)


def _add_data_file_options(p: argparse.ArgumentParser, default: Any) -> None:
    """The user's copies of the packaged data files, over the config file's [data]."""
    p.add_argument("--actions", metavar="FILE", type=Path, default=default,
                   help="action definitions to use instead of the packaged actions.toml")
    p.add_argument("--vocabulary", metavar="FILE", type=Path, default=default,
                   help="class, colour and control words instead of vocabulary.toml")
    p.add_argument("--prompt", metavar="DIR", type=Path, default=default,
                   help="the language model's prompt folder (system.md, examples.toml, "
                        "lexicon.toml) instead of the packaged data/prompt/")


def _use_user_files(args: argparse.Namespace) -> None:
    """The user's config file (NMM_HRI_CONFIG or ~/.config/nmm-hri/config.toml) and the
    data file options, checked and installed before the command runs."""
    from nmm_hri.system import load_user_config, use_config, with_data_files

    use_config(with_data_files(load_user_config(), actions=getattr(args, "actions", None),
                               vocabulary=getattr(args, "vocabulary", None),
                               prompt=getattr(args, "prompt", None)))


def _add_global_options(p: argparse.ArgumentParser) -> None:
    """-v and -q after the sub-command too (`nmm-hri bench skills -q`), unless it has its
    own; SUPPRESS keeps a sub-command's absence from overwriting the global value. The
    data file options too."""
    if not {"--actions", "--vocabulary", "--prompt"} & set(p._option_string_actions):
        _add_data_file_options(p, default=argparse.SUPPRESS)
    if not {"-v", "--verbose"} & set(p._option_string_actions):
        p.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                       help=VERBOSE_HELP)
    if not {"-q", "--quiet"} & set(p._option_string_actions):
        p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                       help=QUIET_HELP)


SIGPIPE_EXIT = 141  # 128 + SIGPIPE: what a shell reports for `yes | head -1`'s `yes`


def _stdout_gone() -> int:
    """The reader of our output went away (`nmm-hri schema | head -1`): stop quietly.
    Point stdout at /dev/null so the interpreter's last flush cannot fail again."""
    import os

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    return SIGPIPE_EXIT


def main(argv: list[str] | None = None) -> int:
    try:
        code = _main(argv)
        sys.stdout.flush()  # inside the try: a reader that left makes this fail too
    except BrokenPipeError:
        return _stdout_gone()
    except SystemExit:  # argparse: --help, --version, a usage error
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            return _stdout_gone()
        raise
    return code


# commands that never render: they skip the GL probe (it loads libEGL: ~30 ms of start-up)
NO_RENDERING = frozenset({"replay", "schema", "journal", "corpus", "examples"})


def _main(argv: list[str] | None) -> int:
    # parsing imports nothing heavy (cli_lazy), so nothing has imported mujoco yet
    args = build_parser().parse_args(argv)
    verbose = getattr(args, "verbose", 0) or 0
    logging.basicConfig(level=logging.DEBUG if verbose > 1 else
                        logging.INFO if verbose else logging.WARNING,
                        format="nmm-hri: %(message)s")
    progress.set_quiet(bool(getattr(args, "quiet", False)))
    if args.command not in NO_RENDERING or verbose:  # -v: say which backend, even there
        from nmm_hri.sim.gl_backend import configure_gl_backend

        gl = configure_gl_backend()  # before anything imports mujoco (MUJOCO_GL is read once)
        logging.getLogger("nmm_hri.cli").info("%s", gl.message)
    try:
        _use_user_files(args)
        code: int = args.func(args)
    except NmmHriError as exc:
        print(f"nmm-hri: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
