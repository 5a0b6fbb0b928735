"""Audio sources behind one interface: iterate :class:`AudioChunk` on the session clock.

- :class:`FileSource`: a WAV/FLAC/OGG file (soundfile), resampled to 16 kHz mono.
- :class:`MicrophoneSource`: a live microphone (sounddevice, the ``hardware`` extra).
- :class:`SimulatedUtterance`: a scripted text spoken by Piper or espeak-ng, placed on the
  session clock at ``t_start``, so the demo and benchmarks run through the real ASR.
- :class:`ArraySource`: samples already in memory.

Every source yields mono float32 chunks at ``SAMPLE_RATE_HZ`` (16 kHz, what every ASR
backend here expects) with ``AudioChunk.t`` = session time of the chunk's first sample.
"""

from __future__ import annotations

import contextlib
import os
import queue
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError, NmmHriError
from nmm_hri.messages import AudioChunk

if TYPE_CHECKING:
    from nmm_hri.speech.tts import WordTime

SAMPLE_RATE_HZ = 16_000
CHUNK_S = 0.032  # 512 samples: one Silero VAD window
MAX_FILE_S = 3600.0  # longer files are refused rather than loaded into memory


class AudioError(NmmHriError):
    """Audio could not be read (missing file, unknown format, empty, too long)."""


def cache_dir(kind: str) -> Path:
    """~/.cache/nmm-hri/<kind> (or $NMM_HRI_CACHE/<kind>), created on first use."""
    root = Path(os.environ.get("NMM_HRI_CACHE", Path.home() / ".cache" / "nmm-hri"))
    path = root / kind
    path.mkdir(parents=True, exist_ok=True)
    return path


def resample(samples: npt.ArrayLike, from_hz: int, to_hz: int = SAMPLE_RATE_HZ
             ) -> npt.NDArray[np.float32]:
    """Band-limited resampling (polyphase if scipy is present, else windowed-sinc FFT)."""
    x = np.asarray(samples, dtype=np.float32)
    if from_hz == to_hz or len(x) == 0:
        return x.astype(np.float32, copy=False)
    if from_hz <= 0:
        raise AudioError(f"sample rate must be positive, got {from_hz}")
    try:
        from math import gcd

        from scipy.signal import resample_poly

        g = gcd(int(from_hz), int(to_hz))
        out_poly: npt.NDArray[np.float32] = resample_poly(x, to_hz // g, from_hz // g).astype(
            np.float32)
        return out_poly
    except ImportError:
        n_out = int(round(len(x) * to_hz / from_hz))
        spec = np.fft.rfft(x)
        keep = min(len(spec), n_out // 2 + 1)
        out = np.fft.irfft(spec[:keep], n_out) * (n_out / len(x))
        return out.astype(np.float32)


def to_mono(samples: npt.ArrayLike) -> npt.NDArray[np.float32]:
    x = np.asarray(samples, dtype=np.float32)
    if x.ndim == 2:
        x = x.mean(axis=1)
    if x.ndim != 1:
        raise AudioError(f"audio must be (n,) or (n, channels), got shape {x.shape}")
    return x


def load_audio(path: str | Path, max_duration_s: float = MAX_FILE_S
               ) -> npt.NDArray[np.float32]:
    """Read a sound file as 16 kHz mono float32 in [-1, 1]."""
    try:
        import soundfile as sf
    except ImportError as exc:
        raise MissingExtraError("soundfile", "speech") from exc
    path = Path(path)
    if not path.is_file():
        raise AudioError(f"no audio file at {path}")
    try:
        info = sf.info(str(path))
    except Exception as exc:  # soundfile raises its own LibsndfileError
        raise AudioError(f"cannot read {path} as audio: {exc}") from exc
    if info.frames == 0:
        raise AudioError(f"{path} holds no samples")
    if info.duration > max_duration_s:
        raise AudioError(f"{path} is {info.duration:.0f} s long; the limit is "
                         f"{max_duration_s:.0f} s (split it, or stream it with FileSource)")
    data, sr = sf.read(str(path), dtype="float32", always_2d=False)
    return resample(to_mono(data), int(sr))


class AudioSource(Protocol):
    """Anything that yields 16 kHz mono chunks on the session clock."""

    def chunks(self) -> Iterator[AudioChunk]: ...


def _chunked(samples: npt.NDArray[np.float32], t0: float, chunk_s: float = CHUNK_S
             ) -> Iterator[AudioChunk]:
    n = int(round(chunk_s * SAMPLE_RATE_HZ))
    for i in range(0, len(samples), n):
        yield AudioChunk(samples=samples[i:i + n], sample_rate_hz=SAMPLE_RATE_HZ,
                         t=t0 + i / SAMPLE_RATE_HZ)


@dataclass
class ArraySource:
    samples: npt.NDArray[np.float32]
    t_start: float = 0.0
    sample_rate_hz: int = SAMPLE_RATE_HZ

    def chunks(self) -> Iterator[AudioChunk]:
        yield from _chunked(resample(to_mono(self.samples), self.sample_rate_hz), self.t_start)


@dataclass
class FileSource:
    """A sound file streamed in blocks (bounded memory even for very long recordings)."""

    path: str | Path
    t_start: float = 0.0
    block_s: float = 10.0

    def chunks(self) -> Iterator[AudioChunk]:
        try:
            import soundfile as sf
        except ImportError as exc:
            raise MissingExtraError("soundfile", "speech") from exc
        path = Path(self.path)
        if not path.is_file():
            raise AudioError(f"no audio file at {path}")
        try:
            f = sf.SoundFile(str(path))
        except Exception as exc:
            raise AudioError(f"cannot read {path} as audio: {exc}") from exc
        with f:
            sr = int(f.samplerate)
            t = self.t_start
            for block in f.blocks(blocksize=int(self.block_s * sr), dtype="float32",
                                  always_2d=True):
                mono = resample(to_mono(block), sr)
                yield from _chunked(mono, t)
                t += len(block) / sr


@dataclass
class SimulatedUtterance:
    """A scripted text spoken by a real synthesiser, placed on the session clock.

    ``text`` may hold fragment separators ("pick... this cup... pour... that") which become
    pauses of ``gap_s``. ``true_words`` gives the synthesiser's word times on the session
    clock (the ground truth a benchmark compares with).
    """

    text: str
    t_start: float = 0.0
    voice: str = "piper"
    rate: float = 1.0
    gap_s: float = 0.35
    lead_s: float = 0.3
    tail_s: float = 0.8

    def render(self) -> tuple[npt.NDArray[np.float32], tuple[WordTime, ...]]:
        """16 kHz samples starting at t_start, and the true word times (session clock)."""
        from nmm_hri.speech.tts import WordTime, synthesise

        res = synthesise(self.text, voice=self.voice, rate=self.rate, gaps_s=self.gap_s,
                         lead_s=self.lead_s, tail_s=self.tail_s)
        words = tuple(WordTime(w.text, w.t_start + self.t_start, w.t_end + self.t_start)
                      for w in res.words)
        return resample(res.samples, res.sample_rate_hz), words

    def chunks(self) -> Iterator[AudioChunk]:
        samples, _ = self.render()
        yield from _chunked(samples, self.t_start)


class MicrophoneSource:
    """A live microphone through sounddevice; ``clock`` gives the session time of 'now'.

    Use as a context manager or call start()/stop(). chunks() blocks on the device and stops
    after ``max_duration_s`` (None: until stop()).
    """

    def __init__(self, device: int | str | None = None, clock: object | None = None,
                 max_duration_s: float | None = None) -> None:
        try:
            import sounddevice
        except (ImportError, OSError) as exc:  # OSError: libportaudio2 missing
            raise MissingExtraError("sounddevice", "hardware") from exc
        self._sd = sounddevice
        self.device = device
        self.max_duration_s = max_duration_s
        self._clock = clock
        self._queue: queue.Queue[npt.NDArray[np.float32]] = queue.Queue(maxsize=500)
        self._stream: object | None = None
        self._t0 = 0.0

    def _now(self) -> float:
        import time

        if callable(self._clock):
            return float(self._clock())
        return time.monotonic()

    def start(self) -> MicrophoneSource:
        def on_audio(indata: npt.NDArray[np.float32], frames: int, t: object, status: object
                     ) -> None:
            # the consumer is too slow: drop, never block the device
            with contextlib.suppress(queue.Full):
                self._queue.put_nowait(indata[:, 0].copy())

        stream = self._sd.InputStream(samplerate=SAMPLE_RATE_HZ, channels=1, dtype="float32",
                                      blocksize=int(CHUNK_S * SAMPLE_RATE_HZ),
                                      device=self.device, callback=on_audio)
        stream.start()
        self._stream = stream
        self._t0 = self._now()
        return self

    def stop(self) -> None:
        if self._stream is not None:
            self._stream.stop()  # type: ignore[attr-defined]
            self._stream.close()  # type: ignore[attr-defined]
            self._stream = None

    def __enter__(self) -> MicrophoneSource:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def chunks(self) -> Iterator[AudioChunk]:
        if self._stream is None:
            raise AudioError("the microphone is not started: use 'with MicrophoneSource()'")
        t = self._t0
        while self._stream is not None:
            try:
                block = self._queue.get(timeout=0.5)
            except queue.Empty:
                continue
            yield AudioChunk(samples=block, sample_rate_hz=SAMPLE_RATE_HZ, t=t)
            t += len(block) / SAMPLE_RATE_HZ
            if self.max_duration_s is not None and t - self._t0 >= self.max_duration_s:
                break
