"""Coverage-guided fuzzing of the parsers with atheris (optional: ``pip install atheris``).

    python -m nmm_hri.safety.atheris_fuzz session -atheris_runs=50000 [corpus_dir]
    python -m nmm_hri.safety.atheris_fuzz reply -max_total_time=60

Targets: ``session`` (bytes -> load_session's JSON + parse_session + fusion + rules +
verifier), ``reply`` (text -> the LLM planner's three reply parsers). An exception other
than the target's clear error stops the run with the input that caused it (libFuzzer's
crash-* file). The seeded campaign in :mod:`.fuzz` is what the bench counts; this finds
inputs the generators there do not think of.
"""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from nmm_hri.errors import SessionFormatError


def _session_target() -> Callable[[bytes], None]:
    from nmm_hri.pipeline import interpret
    from nmm_hri.session.format import load_session

    folder = Path(tempfile.mkdtemp(prefix="nmm-atheris-"))
    path = folder / "s.json"

    def one(data: bytes) -> None:
        path.write_bytes(data)
        try:
            session = load_session(path)
        except SessionFormatError:
            return
        interpret(session.words, session.rays, session.scene, skeletons=session.skeletons,
                  taps=session.taps)

    return one


def _reply_target() -> Callable[[bytes], None]:
    from nmm_hri.planning.llm.parse import (
        ReplyError,
        parse_choice_reply,
        parse_intention_reply,
        parse_program_reply,
    )
    from nmm_hri.session.synth import default_scene
    from nmm_hri.vocabulary import default_vocabulary

    scene, vocab = default_scene(), default_vocabulary()

    def one(data: bytes) -> None:
        text = data.decode("utf-8", "replace")
        for parse in (lambda t: parse_program_reply(t, scene),
                      lambda t: parse_intention_reply(t, scene, vocab),
                      lambda t: parse_choice_reply(t, 4)):
            with contextlib.suppress(ReplyError):
                parse(text)

    return one


TARGETS: dict[str, Callable[[], Callable[[bytes], None]]] = {
    "session": _session_target, "reply": _reply_target}


def seed_corpus(target: str, folder: Path) -> None:
    """Valid inputs to start from (the example sessions, valid replies)."""
    folder.mkdir(parents=True, exist_ok=True)
    if target == "session":
        from nmm_hri.safety.fuzz import seed_sessions

        for i, s in enumerate(seed_sessions()):
            (folder / f"seed{i}.json").write_text(json.dumps(s))
    else:
        from nmm_hri.safety.fuzz import _valid_replies

        for i, r in enumerate(_valid_replies()):
            (folder / f"seed{i}.json").write_text(json.dumps(r))


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv if argv is None else argv)
    if len(args) < 2 or args[1] not in TARGETS:
        raise SystemExit(f"usage: {args[0]} {{{'|'.join(TARGETS)}}} [libFuzzer options]")
    try:
        import atheris
    except ImportError as exc:
        raise SystemExit("this needs atheris: pip install atheris") from exc
    target = args.pop(1)
    with atheris.instrument_imports():
        one = TARGETS[target]()
    if not any(not a.startswith("-") for a in args[1:]):
        corpus = Path(tempfile.mkdtemp(prefix=f"nmm-atheris-{target}-"))
        seed_corpus(target, corpus)
        args.append(str(corpus))
    atheris.Setup(args, one)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
