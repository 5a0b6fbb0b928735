"""A microphone over sounddevice (PortAudio; optional extra ``hardware``).

The device is opened at a rate it supports (its default unless ``device_rate_hz``) and the
audio is converted to mono float32 at ``sample_rate_hz`` (16 kHz, what the ASR wants).
Chunk times count samples from the stream start, so they do not drift. A missing device
lists the input devices there are; a busy one says so.
"""

from __future__ import annotations

import math
import queue
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError, NmmHriError
from nmm_hri.messages import AudioChunk


class MicrophoneError(NmmHriError):
    """The microphone is missing, busy, or stopped delivering audio."""


def load_sounddevice() -> Any:
    try:
        import sounddevice as sd
    except ImportError:
        raise MissingExtraError("sounddevice", "hardware") from None
    except OSError as exc:  # "PortAudio library not found"
        raise MicrophoneError(f"sounddevice could not load PortAudio ({exc}): "
                              "sudo apt-get install libportaudio2") from None
    return sd


def resample(samples: npt.ArrayLike, from_hz: int, to_hz: int) -> npt.NDArray[np.float32]:
    """Band-limited resampling: a windowed-sinc low-pass at the lower Nyquist (when
    downsampling), then linear interpolation. Exact copy when the rates are equal."""
    x = np.asarray(samples, dtype=np.float64)
    if from_hz == to_hz or x.size == 0:
        return x.astype(np.float32)
    if to_hz < from_hz:
        cutoff = 0.5 * to_hz / from_hz * 0.9  # cycles per input sample, with a margin
        half = 32
        n = np.arange(-half, half + 1)
        taps = 2 * cutoff * np.sinc(2 * cutoff * n) * np.blackman(2 * half + 1)
        taps /= taps.sum()
        x = np.convolve(x, taps, mode="same")
    n_out = int(math.floor(x.size * to_hz / from_hz))
    t_out = np.arange(n_out) * (from_hz / to_hz)
    return np.interp(t_out, np.arange(x.size), x).astype(np.float32)


def list_microphones(sd: Any | None = None) -> list[dict[str, Any]]:
    """Input devices: index, name, channels, default sample rate, host API."""
    sd = sd or load_sounddevice()
    out = []
    for i, dev in enumerate(sd.query_devices()):
        if int(dev.get("max_input_channels", 0)) > 0:
            out.append({"index": i, "name": dev["name"], "channels": dev["max_input_channels"],
                        "default_rate_hz": dev.get("default_samplerate")})
    return out


@dataclass(frozen=True)
class MicrophoneConfig:
    """device: index or name substring (None: the system default input).
    sample_rate_hz: what read() returns. chunk_s: audio per chunk."""

    device: int | str | None = None
    sample_rate_hz: int = 16_000
    device_rate_hz: int | None = None
    chunk_s: float = 0.1
    channels: int = 1
    queue_chunks: int = 100


class Microphone:
    """connect, read AudioChunks, disconnect. Use as a context manager."""

    def __init__(self, config: MicrophoneConfig | None = None, *, sd: Any | None = None) -> None:
        self.config = config or MicrophoneConfig()
        self._sd = sd
        self._stream: Any = None
        self._queue: queue.Queue[tuple[npt.NDArray[np.float32], int]] = queue.Queue(
            self.config.queue_chunks)
        self.device_rate_hz = 0
        self.device_name = ""
        self.overflows = 0
        self.dropped_chunks = 0
        self._samples_in = 0
        self._samples_out = 0

    @property
    def connected(self) -> bool:
        return self._stream is not None

    def _resolve_device(self, sd: Any) -> tuple[int | None, dict[str, Any]]:
        device = self.config.device
        try:
            info = sd.query_devices(device, "input")
        except (ValueError, sd.PortAudioError) as exc:
            names = [f"{m['index']}: {m['name']}" for m in list_microphones(sd)]
            listing = "; ".join(names) if names else "none (is one plugged in?)"
            what = "no default input device" if device is None else f"no input device {device!r}"
            raise MicrophoneError(f"{what} ({exc}). Input devices: {listing}") from None
        index = info.get("index", device if isinstance(device, int) else None)
        return index, dict(info)

    def connect(self) -> None:
        if self.connected:
            return
        sd = self._sd = self._sd or load_sounddevice()
        index, info = self._resolve_device(sd)
        rate = int(self.config.device_rate_hz or info.get("default_samplerate") or 48_000)
        self.device_rate_hz, self.device_name = rate, str(info.get("name", index))
        blocksize = max(1, round(rate * self.config.chunk_s))
        self._samples_in = self._samples_out = 0  # before start: the callback counts them
        try:
            stream = sd.InputStream(device=index, samplerate=rate, channels=self.config.channels,
                                    dtype="float32", blocksize=blocksize,
                                    callback=self._callback)
            stream.start()
        except sd.PortAudioError as exc:
            text = str(exc)
            if "unavailable" in text.lower() or "busy" in text.lower() or "-9985" in text:
                raise MicrophoneError(f"the microphone {self.device_name!r} is busy: another "
                                      f"program is using it ({text})") from None
            raise MicrophoneError(f"could not open the microphone {self.device_name!r} at "
                                  f"{rate} Hz: {text}") from None
        self._stream = stream

    def _callback(self, indata: Any, frames: int, time_info: Any, status: Any) -> None:
        if status and getattr(status, "input_overflow", False):
            self.overflows += 1
        mono = np.asarray(indata, dtype=np.float32)
        if mono.ndim == 2:
            mono = mono.mean(axis=1)
        start = self._samples_in
        self._samples_in += frames
        try:
            self._queue.put_nowait((mono.copy(), start))
        except queue.Full:
            self.dropped_chunks += 1

    def read(self, timeout_s: float = 1.0) -> AudioChunk:
        if not self.connected:
            raise MicrophoneError("Microphone.read() needs connect() first")
        try:
            block, start = self._queue.get(timeout=timeout_s)
        except queue.Empty:
            raise MicrophoneError(f"the microphone {self.device_name!r} sent no audio for "
                                  f"{timeout_s:.1f} s (unplugged?)") from None
        out = resample(block, self.device_rate_hz, self.config.sample_rate_hz)
        t = start / self.device_rate_hz
        return AudioChunk(out, self.config.sample_rate_hz, t)

    def chunks(self, seconds: float | None = None) -> Iterator[AudioChunk]:
        got = 0.0
        while seconds is None or got < seconds:
            chunk = self.read()
            got += len(chunk.samples) / chunk.sample_rate_hz
            yield chunk

    def disconnect(self) -> None:
        if self._stream is not None:
            try:
                self._stream.stop()
                self._stream.close()
            finally:
                self._stream = None

    def __enter__(self) -> Microphone:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()


__all__ = ["Microphone", "MicrophoneConfig", "MicrophoneError", "list_microphones",
           "load_sounddevice", "resample"]
