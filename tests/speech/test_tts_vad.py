from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.speech.audio import SAMPLE_RATE_HZ, SimulatedUtterance, resample
from nmm_hri.speech.tts import SynthesisError, split_fragments, synthesise
from nmm_hri.speech.vad import VoiceActivityDetector


def test_fragments_split_on_pauses() -> None:
    assert split_fragments("pick... this cup | pour, that") == ["pick", "this cup", "pour", "that"]


@pytest.mark.parametrize("voice", ["espeak", "piper"])
def test_synthesis_reports_ordered_word_times(voice: str) -> None:
    res = synthesise("pick... this cup", voice=voice, gaps_s=0.5, lead_s=0.3)
    assert [w.text for w in res.words] == ["pick", "this", "cup"]
    starts = [w.t_start for w in res.words]
    assert starts == sorted(starts)
    assert 0.25 <= starts[0] <= 0.4  # lead silence
    assert res.words[1].t_start - res.words[0].t_end >= 0.45  # the pause
    assert all(w.t_end > w.t_start for w in res.words)
    assert res.words[-1].t_end <= res.duration_s


def test_simulated_utterance_is_on_the_session_clock() -> None:
    samples, words = SimulatedUtterance("pick... this", t_start=12.0, voice="espeak").render()
    assert words[0].t_start > 12.0 and len(samples) > SAMPLE_RATE_HZ * 0.5


def test_bad_synthesis_requests() -> None:
    with pytest.raises(SynthesisError):
        synthesise("...", voice="espeak")
    with pytest.raises(SynthesisError):
        synthesise("pick this", voice="nobody")


def test_vad_finds_fragments_and_ignores_silence() -> None:
    res = synthesise("pick... this cup", voice="espeak", gaps_s=0.6)
    x = resample(res.samples, res.sample_rate_hz)
    vad = VoiceActivityDetector()
    segments = vad.feed(x) + vad.flush()
    assert len(segments) == 2
    assert abs(segments[0].t_start - res.words[0].t_start) < 0.12
    assert abs(segments[1].t_start - res.words[1].t_start) < 0.12
    vad.reset()
    assert vad.feed(np.zeros(SAMPLE_RATE_HZ * 3, np.float32)) + vad.flush() == []
