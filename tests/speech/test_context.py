from __future__ import annotations

from nmm_hri.speech.context import SpeechContext


def test_scene_narrows_class_and_colour_words() -> None:
    ctx = SpeechContext.make(["cup"], ["red"])
    assert "mug" in ctx.class_words and "bowl" not in ctx.class_words
    assert "table" in ctx.class_words  # always present
    assert ctx.colour_words == ("red",)
    assert "pour" in ctx.action_words and "this" in ctx.pronoun_words


def test_jsgf_names_the_scene_words_only() -> None:
    grammar = SpeechContext.make(["cup"], ["red"]).jsgf()
    assert grammar.startswith("#JSGF V1.0;")
    assert "cup" in grammar and "red" in grammar and "bowl" not in grammar


def test_keyword_kinds() -> None:
    ctx = SpeechContext()
    assert ctx.keyword_kind("pour") == "action"
    assert ctx.keyword_kind("that") == "pronoun"
    assert ctx.keyword_kind("slowly") == "metric"
    assert ctx.keyword_kind("90") == "number"
    assert ctx.keyword_kind("finish") == "control"
    assert ctx.keyword_kind("it") is None
    assert "bottle" in ctx.whisper_prompt
