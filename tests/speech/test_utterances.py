"""The always-on microphone's utterances, cut from a real synthesised voice by Silero VAD."""

from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.speech.audio import SAMPLE_RATE_HZ, resample
from nmm_hri.speech.tts import synthesise
from nmm_hri.speech.utterances import (
    Utterance,
    UtteranceConfig,
    UtteranceSegmenter,
    UtteranceStarted,
)


def _voice(text: str, gaps_s: float = 0.5) -> np.ndarray:
    res = synthesise(text, voice="espeak", gaps_s=gaps_s, lead_s=0.0, tail_s=0.0)
    return resample(res.samples, res.sample_rate_hz, SAMPLE_RATE_HZ)


def _silence(s: float) -> np.ndarray:
    return np.zeros(int(s * SAMPLE_RATE_HZ), np.float32)


def _feed(seg: UtteranceSegmenter, stream: np.ndarray, chunk_s: float = 0.1) -> list:
    n = int(chunk_s * SAMPLE_RATE_HZ)
    events = []
    for i in range(0, len(stream), n):
        events.extend(seg.feed(stream[i:i + n]))
    return events


def test_two_commands_with_a_long_pause_between_are_two_utterances() -> None:
    first = _voice("pick... the red cup", gaps_s=0.5)  # a hesitation inside the command
    second = _voice("put it on the plate")
    stream = np.concatenate([_silence(1.0), first, _silence(2.0), second, _silence(1.5)])
    events = _feed(UtteranceSegmenter(), stream)
    kinds = [type(e) for e in events]
    assert kinds == [UtteranceStarted, Utterance, UtteranceStarted, Utterance], kinds
    one, two = events[1], events[3]
    assert isinstance(one, Utterance) and isinstance(two, Utterance)
    # each holds its whole command (the hesitation did not split the first), little more
    assert len(first) / SAMPLE_RATE_HZ - 0.2 <= one.duration_s <= len(first) / SAMPLE_RATE_HZ + 0.6
    assert 0.6 <= one.t_start <= 1.0 and events[0].t_start == one.t_start
    assert 1.0 + len(first) / SAMPLE_RATE_HZ + 1.5 <= two.t_start
    assert not one.cut and not two.cut


def test_silence_and_a_click_are_no_utterance_and_flush_ends_an_open_one() -> None:
    seg = UtteranceSegmenter()
    click = _silence(0.5)
    click[100:180] = 0.9
    assert _feed(seg, np.concatenate([_silence(2.0), click, _silence(2.0)])) == []
    started = _feed(seg, _voice("hand me the bottle"))
    assert [type(e) for e in started] == [UtteranceStarted] and seg.in_utterance
    ended = seg.flush()
    assert len(ended) == 1 and isinstance(ended[0], Utterance) and ended[0].duration_s > 0.5


def test_a_long_utterance_is_cut() -> None:
    seg = UtteranceSegmenter(UtteranceConfig(max_utterance_s=1.0))
    events = _feed(seg, _voice("pick up the red cup and put it on the plate and then wipe "
                               "the table", gaps_s=0.1))
    cuts = [e for e in events if isinstance(e, Utterance)]
    assert cuts and cuts[0].cut and cuts[0].duration_s <= 1.0 + 0.4


def test_bad_audio_is_refused() -> None:
    with pytest.raises(ValueError):
        UtteranceSegmenter(UtteranceConfig(end_silence_s=0.0))
