"""The always-on microphone's listener: real audio in, utterances to the recogniser, words out
(the recogniser is a stand-in here: the browser test runs the real one)."""

from __future__ import annotations

import threading
import time

import numpy as np

from nmm_hri.speech.audio import SAMPLE_RATE_HZ, resample
from nmm_hri.speech.tts import synthesise
from nmm_hri.ui.listener import CommandListener


class _Recogniser:
    name = "stand-in"

    def __init__(self, fail: bool = False) -> None:
        self.heard: list[float] = []  # seconds of audio per utterance
        self.fail = fail

    def recognise(self, samples: np.ndarray) -> list[tuple[str, float, float, float]]:
        self.heard.append(len(samples) / SAMPLE_RATE_HZ)
        if self.fail:
            raise RuntimeError("no model")
        return [("pick", 0.1, 0.3, 0.9), ("it", 0.35, 0.5, 0.9)]


def _pcm16(seconds_of_silence: float, text: str | None = None) -> bytes:
    parts = [np.zeros(int(seconds_of_silence * SAMPLE_RATE_HZ), np.float32)]
    if text:
        res = synthesise(text, voice="espeak", lead_s=0.0, tail_s=0.0)
        parts.insert(0, resample(res.samples, res.sample_rate_hz, SAMPLE_RATE_HZ))
    x = np.concatenate(parts)
    return (np.clip(x, -1, 1) * 32767).astype("<i2").tobytes()


def _stream(listener: CommandListener, data: bytes, chunk: int = 3200) -> None:
    for i in range(0, len(data), chunk):  # ~100 ms chunks, as the page sends them
        listener.feed(data[i:i + chunk])


def _wait(done: threading.Event, timeout_s: float = 30.0) -> bool:
    return done.wait(timeout_s)


def test_each_utterance_said_without_the_button_is_recognised() -> None:
    recogniser = _Recogniser()
    starts: list[float] = []
    words: list[list[tuple[str, float, float, float]]] = []
    two = threading.Event()

    def heard(w: list[tuple[str, float, float, float]]) -> None:
        words.append(w)
        if len(words) == 2:
            two.set()

    listener = CommandListener(recogniser, lambda: starts.append(time.monotonic()), heard,
                               lambda reason: None)
    try:
        _stream(listener, _pcm16(1.0) + _pcm16(1.6, "pick up the red cup")
                + _pcm16(1.6, "put it on the plate"))
        assert _wait(two), f"heard {len(words)} utterances"
        assert len(starts) == 2 and words[0][0][0] == "pick"
        assert len(recogniser.heard) == 2 and all(0.7 < s < 3.0 for s in recogniser.heard)
        assert listener.utterances == 2
    finally:
        listener.close()


def test_a_reset_drops_the_open_utterance_and_a_failure_is_reported() -> None:
    recogniser = _Recogniser(fail=True)
    errors: list[str] = []
    failed = threading.Event()
    listener = CommandListener(recogniser, lambda: None, lambda w: None,
                               lambda reason: (errors.append(reason), failed.set()))
    try:
        said = _pcm16(0.0, "pick up the red cup")
        _stream(listener, said[: len(said) // 2])
        listener.reset()  # the talk button was pressed: this half is the button's
        _stream(listener, _pcm16(1.6))
        _stream(listener, _pcm16(1.6, "hand me the bottle"))
        assert _wait(failed)
        assert len(recogniser.heard) == 1 and recogniser.heard[0] > 0.6
        assert errors == ["speech recognition failed: no model"]
        assert listener.running  # a failed recognition does not end the listener
    finally:
        listener.close()
    assert not listener.running
