"""The language benchmark: its corpus is in step with the hand-written source, and its
scoring tells a question from a wrong program."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from nmm_hri.bench.language import (
    CORPUS_DIR,
    CorpusError,
    build_corpus,
    compile_item,
    run_language_bench,
    score,
)
from nmm_hri.messages import Intention, IntentStep, Verdict

SCENES = json.loads((CORPUS_DIR / "scenes.json").read_text())["scenes"]


@pytest.mark.parametrize("part", sorted(p.stem for p in CORPUS_DIR.glob("*.jsonl")))
def test_committed_sessions_are_built_from_the_source(part: str, tmp_path: Path) -> None:
    fresh = build_corpus(CORPUS_DIR / f"{part}.jsonl", tmp_path)
    committed = CORPUS_DIR / "sessions" / part
    assert len(fresh) == len(list(committed.glob("*.json")))
    for path in fresh:
        assert path.read_text() == (committed / path.name).read_text(), (
            f"{path.name}: run `nmm-hri corpus build`")


def test_an_item_becomes_a_timed_session_with_rays_at_the_marked_object() -> None:
    item = {"id": "x", "category": "polite", "scene": "kitchen", "holding": None,
            "say": "could you pick this@cup_red up, please", "expect": ["pick cup_red"]}
    session = compile_item(item, SCENES)
    texts = [w["text"] for w in session["words"]]
    assert texts == ["could", "you", "pick", "this", "up,", "please"]
    this = session["words"][3]
    assert session["rays"] and all(this["t_start"] - 0.31 <= r["t"] <= this["t_end"] + 0.51
                                   for r in session["rays"])
    times = [w["t_start"] for w in session["words"]]
    assert times == sorted(times)
    # the comma is a pause
    gaps = [b["t_start"] - a["t_end"]
            for a, b in zip(session["words"], session["words"][1:], strict=False)]
    assert gaps[4] > gaps[0]


def test_bad_items_are_refused_with_the_reason() -> None:
    item = {"id": "x", "category": "polite", "scene": "kitchen", "holding": None,
            "say": "pick this@banana", "expect": ["pick cup_red"]}
    with pytest.raises(CorpusError, match="banana"):
        compile_item(item, SCENES)
    with pytest.raises(CorpusError, match="not a step"):
        compile_item({**item, "say": "pick it", "expect": ["juggle cup_red"]}, SCENES)


def _intent(*steps: tuple[str, str | None]) -> Intention:
    return Intention(tuple(IntentStep(a, o) for a, o in steps), "")


def test_scoring_counts_a_wrong_program_apart_from_a_question() -> None:
    want = ["pick cup_red", "pass"]
    right = _intent(("pick", "cup_red"), ("pass", None))
    other = _intent(("pick", "cup_blue"), ("pass", None))
    assert score(want, None, Verdict.OK, right) == "correct"
    assert score(want, None, Verdict.OK, other) == "wrong"
    assert score(want, None, Verdict.CLARIFY, None) == "asked"
    assert score(want, None, Verdict.REJECTED, None) == "refused"
    assert score(want, None, Verdict.REJECTED, right) == "infeasible"
    assert score("cancel", None, Verdict.OK, right) == "wrong"
    assert score("clarify", None, Verdict.REJECTED, None) == "correct"
    # the angle is part of the meaning: "halfway" is not the default 90 degrees
    half = Intention((IntentStep("pour", "bowl_green", (("angle_deg", 45.0),)),), "")
    assert score(["pour bowl_green angle=45"], "cup_red", Verdict.OK, half) == "correct"
    assert score(["pour bowl_green"], "cup_red", Verdict.OK, half) == "wrong"


def test_the_bench_runs_on_any_folder_of_sessions(tmp_path: Path) -> None:
    for path in sorted((CORPUS_DIR / "sessions" / "tune").glob("*.json"))[:12]:
        shutil.copy(path, tmp_path / path.name)
    result = run_language_bench(tmp_path, "rules")
    assert result["items"] == 12
    assert sum(result["counts"].get(k, 0) for k in ("correct", "asked", "refused", "wrong")) == 12
    assert result["understanding_ms_p95"] >= 0.0
    with pytest.raises(CorpusError, match="no session files"):
        run_language_bench(tmp_path / "empty", "rules")


def test_the_named_thing_just_behind_the_one_pointed_at_asks() -> None:
    """Breakfast: from the person the red cup stands just behind the bottle, so a ray on the
    bottle passes 2-3 cm from the cup. "the red cup" said while pointing at the bottle is a
    question, not the cup."""
    from nmm_hri.pipeline import interpret_as_live
    from nmm_hri.session.format import loads_session

    item = {"id": "x", "category": "point_no_pronoun", "scene": "breakfast", "holding": None,
            "say": "give me the red cup@bottle", "expect": "clarify"}
    session = loads_session(json.dumps(compile_item(item, SCENES)))
    outcome = interpret_as_live(session.words, session.rays, session.scene)
    assert outcome.verdict is Verdict.CLARIFY and "bottle" in outcome.reason, outcome.reason
    plain = loads_session(json.dumps(compile_item(
        {**item, "say": "give me the red cup@cup_red", "expect": ["pick cup_red", "pass"]},
        SCENES)))
    assert interpret_as_live(plain.words, plain.rays, plain.scene).verdict is Verdict.OK
