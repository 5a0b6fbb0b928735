"""Spoken feedback without a browser: the robot's sentences become real, decodable WAVs."""

from __future__ import annotations

import io
import threading
import time
import wave
from typing import Any

import numpy as np
import pytest

from nmm_hri.ui.voice import SpokenFeedback, detect_voice, wav_bytes


def _feedback(voice: str) -> tuple[SpokenFeedback, list[dict[str, Any]], threading.Event]:
    events: list[dict[str, Any]] = []
    got = threading.Event()

    def publish(msg: dict[str, Any]) -> None:
        events.append(msg)
        got.set()

    fb = SpokenFeedback(publish, voice)
    if not fb.available:
        pytest.skip(f"no {voice} voice: {fb.reason}")
    return fb, events, got


def test_wav_bytes_round_trip() -> None:
    tone = 0.5 * np.sin(np.linspace(0, 2 * np.pi * 440, 22050)).astype(np.float32)
    with wave.open(io.BytesIO(wav_bytes(tone, 22050))) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 22050)
        pcm = np.frombuffer(w.readframes(w.getnframes()), "<i2")
    assert len(pcm) == 22050 and abs(int(pcm.max()) - 16383) < 50


def test_voice_off_and_unknown() -> None:
    assert detect_voice("off")[0] is None
    name, reason = detect_voice("klingon")
    assert name is None and "klingon" in reason


@pytest.mark.parametrize("voice", ["espeak", "piper"])
def test_a_listening_page_gets_the_sentence_as_a_wav(voice: str) -> None:
    fb, events, got = _feedback(voice)
    fb.say("which cup, the red or the blue?")  # nobody listens: nothing is synthesised
    time.sleep(0.3)
    assert events == [] and fb.spoken == 0
    fb.listen(True)
    fb.say("which cup, the red or the blue?")
    assert got.wait(60), "no speech_audio event"
    fb.close()
    (msg,) = events
    assert msg["kind"] == "speech_audio", msg
    p = msg["payload"]
    assert p["text"] == "which cup, the red or the blue?" and p["voice"] == voice
    data = fb.wav(p["id"])
    assert data is not None and p["url"].endswith(p["id"] + ".wav")
    with wave.open(io.BytesIO(data)) as w:
        n, rate = w.getnframes(), w.getframerate()
        pcm = np.frombuffer(w.readframes(n), "<i2").astype(np.float32) / 32768.0
    assert 1.0 < n / rate < 5.0, n / rate  # eight words, spoken
    assert float(np.sqrt(np.mean(pcm**2))) > 0.01  # not silence
    assert fb.wav("nope") is None
