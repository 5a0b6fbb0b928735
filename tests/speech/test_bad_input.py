"""Bad input: a clear status or error, no crash, bounded memory, no invented command words."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from nmm_hri.errors import MissingExtraError
from nmm_hri.messages import AudioChunk
from nmm_hri.speech import (
    AudioError,
    BackendError,
    FileSource,
    StreamingRecogniser,
    get_backend,
    recognise_file,
    recognise_samples,
)
from nmm_hri.speech.audio import SAMPLE_RATE_HZ, SimulatedUtterance
from nmm_hri.speech.context import SpeechContext

COMMAND_KINDS = ("action", "class", "colour", "pronoun", "metric", "control")


def _commands(words: list) -> list[str]:  # type: ignore[type-arg]
    ctx = SpeechContext()
    return [w.text for w in words if ctx.keyword_kind(w.text) in COMMAND_KINDS]


def test_silence_gives_no_words() -> None:
    words, reports = recognise_samples(np.zeros(SAMPLE_RATE_HZ * 4, np.float32),
                                       backend="whisper-tiny")
    assert words == [] and reports == []


@pytest.mark.parametrize("backend", ["default", "whisper-tiny", "sphinx"])
def test_noise_only_invents_no_command_words(backend: str) -> None:
    rng = np.random.default_rng(3)
    noise = (0.05 * rng.standard_normal(SAMPLE_RATE_HZ * 4)).astype(np.float32)
    hum = 0.05 * np.sin(2 * np.pi * 120 * np.arange(len(noise)) / SAMPLE_RATE_HZ)
    words, _ = recognise_samples(noise + hum.astype(np.float32), backend=backend)
    assert _commands(words) == []


@pytest.mark.parametrize("backend", ["default", "whisper-tiny"])
def test_clipped_audio_is_still_recognised(backend: str) -> None:
    samples, _ = SimulatedUtterance("pick... this cup", voice="espeak").render()
    clipped = np.clip(samples * 8.0, -1.0, 1.0)
    words, _ = recognise_samples(clipped, backend=backend)
    assert "cup" in [w.text for w in words] or "this" in [w.text for w in words]


def test_nan_and_out_of_range_samples_do_not_crash() -> None:
    x = np.full(SAMPLE_RATE_HZ, np.nan, np.float32)
    words, _ = recognise_samples(x, backend="sphinx")
    assert words == []


def test_wrong_sample_rate_file_is_resampled(tmp_path: Path) -> None:
    samples, truth = SimulatedUtterance("pick... this cup", voice="espeak").render()
    from nmm_hri.speech.audio import resample

    path = tmp_path / "stereo_44k.wav"
    x44 = resample(samples, SAMPLE_RATE_HZ, 44100)
    sf.write(path, np.stack([x44, x44], axis=1), 44100)
    words = recognise_file(path, backend="whisper-tiny")
    assert "cup" in [w.text for w in words]
    # a chunk at 8 kHz fed to the stream is resampled too
    rec = StreamingRecogniser("sphinx")
    x8 = resample(samples, SAMPLE_RATE_HZ, 8000)
    events = rec.feed(AudioChunk(x8, 8000, 0.0)) + rec.flush()
    assert events and abs(rec.reports[0].t_start - truth[0].t_start) < 0.2


def test_unreadable_files_raise_audio_error(tmp_path: Path) -> None:
    with pytest.raises(AudioError, match="no audio file"):
        recognise_file(tmp_path / "missing.wav")
    junk = tmp_path / "junk.wav"
    junk.write_bytes(b"this is not audio")
    with pytest.raises(AudioError, match="cannot read"):
        recognise_file(junk)
    empty = tmp_path / "empty.wav"
    sf.write(empty, np.zeros(0, np.float32), 16000)
    with pytest.raises(AudioError, match="no samples"):
        recognise_file(empty)


def test_ten_minutes_stream_in_bounded_memory(tmp_path: Path) -> None:
    path = tmp_path / "long.flac"
    rng = np.random.default_rng(0)
    with sf.SoundFile(path, "w", 16000, 1, format="FLAC") as f:
        for _ in range(60):  # 10 minutes of quiet room noise
            f.write((0.002 * rng.standard_normal(16000 * 10)).astype(np.float32))
    rec = StreamingRecogniser("sphinx")
    biggest = 0
    n_words = 0
    for chunk in FileSource(path).chunks():
        n_words += len(rec.feed(chunk))
        biggest = max(biggest, len(rec._buffer))
    n_words += len(rec.flush())
    assert n_words == 0
    assert biggest < SAMPLE_RATE_HZ * 20  # never more than one segment + pre-roll
    with pytest.raises(AudioError, match="limit"):
        from nmm_hri.speech.audio import load_audio

        load_audio(path, max_duration_s=60.0)


def test_unknown_and_unconfigured_backends_say_what_exists(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    with pytest.raises(BackendError, match="whisper-tiny"):
        get_backend("nope")
    from nmm_hri.speech.backends import VoskBackend

    monkeypatch.delenv("NMM_HRI_VOSK_MODEL", raising=False)
    with pytest.raises((BackendError, MissingExtraError)):
        VoskBackend()


def test_microphone_without_sounddevice_names_the_extra(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    from nmm_hri.speech.audio import MicrophoneSource

    monkeypatch.setitem(sys.modules, "sounddevice", None)
    with pytest.raises(MissingExtraError, match="hardware"):
        MicrophoneSource()


def _music(seconds: float = 4.0) -> np.ndarray:  # type: ignore[type-arg]
    """A melody of harmonic notes with attacks and decays (no words in it)."""
    sr = SAMPLE_RATE_HZ
    notes = [262, 330, 392, 523, 392, 330, 294, 349]
    per = int(sr * seconds / len(notes))
    t = np.arange(per) / sr
    env = np.exp(-3.0 * t) * np.minimum(1.0, t / 0.01)
    out = [sum(0.3 / k * np.sin(2 * np.pi * f * k * t) for k in (1, 2, 3, 4)) * env
           for f in notes]
    return np.concatenate(out).astype(np.float32)


def _coughs() -> np.ndarray:  # type: ignore[type-arg]
    """Three cough-like bursts: band-limited noise with a sharp onset, in silence."""
    sr = SAMPLE_RATE_HZ
    rng = np.random.default_rng(7)
    parts = [np.zeros(int(0.5 * sr))]
    for _ in range(3):
        n = int(0.3 * sr)
        burst = np.fft.irfft(np.fft.rfft(rng.standard_normal(n)) *
                             (np.fft.rfftfreq(n, 1 / sr) < 2500), n)
        t = np.arange(n) / sr
        parts += [0.6 * burst / np.abs(burst).max() * np.exp(-12 * t), np.zeros(int(0.4 * sr))]
    return np.concatenate(parts).astype(np.float32)


@pytest.mark.parametrize("kind", ["music", "cough"])
@pytest.mark.parametrize("backend", ["default", "whisper-tiny"])
def test_music_and_coughs_invent_no_command_words(kind: str, backend: str) -> None:
    samples = _music() if kind == "music" else _coughs()
    words, _ = recognise_samples(samples, backend=backend)
    assert _commands(words) == [], [w.raw for w in words]
