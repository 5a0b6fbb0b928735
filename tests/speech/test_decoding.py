"""Whisper decoding details: the scene-constrained second pass, prompt copies, early decode."""

from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.speech import StreamConfig, StreamingRecogniser, get_backend
from nmm_hri.speech.audio import ArraySource, SimulatedUtterance
from nmm_hri.speech.backends import (
    HeardFragment,
    WhisperBackend,
    _collapse,
    _copied,
    _drop_repeats,
    _loops,
    _pieces,
)
from nmm_hri.speech.context import SpeechContext


def test_a_copied_prompt_is_cut_but_one_shared_word_is_kept() -> None:
    assert _copied("pick this paper", ["Take", "this", "paper.", "Throw", "it."]) == 0
    assert _copied("take this paper", ["Take", "this", "paper.", "Throw", "it."]) == 3
    assert _copied("pick this cup pour", ["Pour", "it."]) == 0  # "pour... pour it" is real
    assert _copied("pick this cup pour", ["Pour."]) == 1  # the whole fragment is a copy
    assert _copied("", ["Pour."]) == 0


def test_loops_are_found_and_cut_but_a_real_repeat_is_kept() -> None:
    assert _collapse(_pieces("Slowly. Slowly. Slowly. Slowly")) == ["Slowly."]
    assert _collapse(_pieces("It's a cup, a cup, a cup, a cup.")) == ["It's", "a", "cup,"]
    assert _collapse(_pieces("Pour. Pour it.")) == ["Pour.", "Pour", "it."]
    assert _loops(_pieces("back, back, back")) and _loops(_pieces("a cup, a cup, a cup"))
    assert not _loops(_pieces("That plate. That plate. Finish."))


def test_the_fast_backend_decodes_in_a_short_window_with_a_constrained_beam() -> None:
    backend = get_backend("whisper-tiny-fast")
    assert isinstance(backend, WhisperBackend)
    # the goals' finalisation <= 300 ms rules out the 30 s window on 2 cores (see README)
    assert backend.encoder_s is not None and backend.encoder_s <= 10
    assert backend.constrain_beam is not None and backend.constrain_beam > 1


@pytest.mark.parametrize("word", ["slowly", "pour"])
def test_a_lone_command_word_comes_out_as_that_word(word: str) -> None:
    backend = get_backend("default")
    assert isinstance(backend, WhisperBackend) and backend.constrain_margin is not None
    samples, _ = SimulatedUtterance(word, t_start=0.0, voice="espeak").render()
    ctx = SpeechContext.make(["cup", "bowl"], ["red", "blue"])
    heard = [w.text.strip(".,!?").lower() for w in backend.recognise(samples, ctx)]
    assert heard == [word], heard


def test_early_decode_gives_the_same_words_and_is_ready_before_the_decision() -> None:
    utterance = SimulatedUtterance("pick... this cup... pour it into that bowl", t_start=3.0,
                                   voice="piper")
    runs = {}
    for early in (False, True):
        rec = StreamingRecogniser("default", config=StreamConfig(early_decode=early))
        words = [e.word for e in rec.run(utterance.chunks()) if e.final]
        runs[early] = (words, rec.reports)
    assert [w.text for w in runs[True][0]] == [w.text for w in runs[False][0]]
    # the same audio is decoded; pocketsphinx's aligner keeps noise/CMN estimates across
    # clips, so a second run may place a word one 10 ms frame apart
    early_t = [w.t_start for w in runs[True][0]]
    late_t = [w.t_start for w in runs[False][0]]
    assert max(abs(a - b) for a, b in zip(early_t, late_t, strict=True)) <= 0.011
    early_reports = runs[True][1]
    assert any(r.t_ready is not None for r in early_reports)
    for r in early_reports:
        # never sooner than the VAD's own decision
        assert r.finalize_latency_s >= r.t_decided - r.t_speech_end - 1e-9
    assert all(r.t_ready is None for r in runs[False][1])


def test_a_doubled_command_in_one_fragment_is_read_once() -> None:
    def once(text: str) -> list[str]:
        return [t for t, _ in _drop_repeats([(p, 0.9) for p in _pieces(text)])]

    assert once("Throw it. Throw it.") == ["Throw", "it."]
    assert once("Give it to me. Give it to me. Finish.") == ["Give", "it", "to", "me.", "Finish."]
    real = "Pick that cup. Pour into this cup."
    assert once(real) == _pieces(real)
    # the reading begun again and cut short by the length cap
    assert once("Grab this grey bottle. Grab this grey") == ["Grab", "this", "grey", "bottle."]
    # a stop or cancel said twice is said twice on purpose
    assert once("Stop. Stop.") == ["Stop.", "Stop."]
    assert once("Cancel, cancel that.") == ["Cancel,", "cancel", "that."]
    assert once("Stop that. Stop that.") == ["Stop", "that.", "Stop", "that."]


def test_the_earlier_fragment_is_heard_again_but_not_written_again() -> None:
    backend = get_backend("whisper-tiny-fast")
    assert isinstance(backend, WhisperBackend) and backend.audio_context
    ctx = SpeechContext.make(["cup", "bottle"], ["red"])
    first, _ = SimulatedUtterance("take that bottle", voice="piper", lead_s=0.1,
                                  tail_s=0.1).render()
    second, _ = SimulatedUtterance("pour it", voice="piper", lead_s=0.1, tail_s=0.1).render()
    before = (HeardFragment(first, "Take that bottle."),)
    heard = [w.text.strip(".,!?").lower() for w in backend.recognise(second, ctx, "", before)]
    assert heard == ["pour", "it"], heard


def test_the_stream_keeps_an_utterance_s_fragments_as_context_and_forgets_them_after_a_pause(
) -> None:
    seen: list[tuple[str, ...]] = []
    backend = get_backend("whisper-tiny-fast")
    assert isinstance(backend, WhisperBackend)

    class Spy:
        name = backend.name
        audio_context = True

        def recognise_heard(self, samples, context, previous="", before=()):  # type: ignore[no-untyped-def]
            seen.append(tuple(f.text for f in before))
            return backend.recognise_heard(samples, context, previous, before)

    one, _ = SimulatedUtterance("pick this cup... pour it", voice="piper", gap_s=0.6).render()
    two, _ = SimulatedUtterance("pour it", voice="piper").render()
    pause = np.zeros(int(4.0 * 16000), np.float32)  # longer than StreamConfig.context_reset_s
    rec = StreamingRecogniser(Spy(), config=StreamConfig(early_decode=False))  # type: ignore[arg-type]
    list(rec.run(ArraySource(np.concatenate([one, pause, two])).chunks()))
    assert len(seen) == 3, seen
    assert seen[0] == () and len(seen[1]) == 1 and "cup" in seen[1][0].lower()
    assert seen[2] == ()  # a new utterance: no context


def test_each_word_has_its_own_confidence() -> None:
    backend = get_backend("default")
    assert isinstance(backend, WhisperBackend) and backend.word_confidence
    samples, _ = SimulatedUtterance("pour it into the green bowl", t_start=0.0,
                                    voice="espeak").render()
    ctx = SpeechContext.make(["cup", "bowl"], ["red", "green"])
    words = backend.recognise(samples, ctx)
    confs = [w.confidence for w in words]
    assert len(words) >= 4 and all(0.0 <= c <= 1.0 for c in confs)
    assert len(set(confs)) > 1, confs  # not the fragment's one figure for every word
    try:
        backend.word_confidence = False
        same = [w.confidence for w in backend.recognise(samples, ctx)]
    finally:
        backend.word_confidence = True
    assert len(set(same)) == 1
