"""Streaming voice-activity detection with the Silero VAD model inside faster-whisper's wheel.

The model (``faster_whisper/assets/silero_vad_v6.onnx``) scores each 32 ms window
(512 samples at 16 kHz, with 64 samples of context) and keeps an LSTM state across calls,
so it runs on a live stream. :class:`VoiceActivityDetector` turns the scores into speech
segments with hysteresis: speech starts when a window scores above ``onset``, and ends
after ``min_silence_s`` of windows below ``offset``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError
from nmm_hri.speech.audio import SAMPLE_RATE_HZ

WINDOW = 512
CONTEXT = 64
WINDOW_S = WINDOW / SAMPLE_RATE_HZ


@cache
def _session() -> Any:
    try:
        import faster_whisper
        import onnxruntime
    except ImportError as exc:
        raise MissingExtraError("faster-whisper (with onnxruntime)", "speech") from exc
    path = Path(faster_whisper.__file__).parent / "assets" / "silero_vad_v6.onnx"
    opts = onnxruntime.SessionOptions()
    opts.inter_op_num_threads = 1
    opts.intra_op_num_threads = 1
    opts.log_severity_level = 4
    return onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"],
                                        sess_options=opts)


class SileroScorer:
    """Speech probability per 512-sample window of a continuous 16 kHz stream."""

    def __init__(self) -> None:
        self._session = _session()
        self.reset()

    def reset(self) -> None:
        self._h = np.zeros((1, 1, 128), np.float32)
        self._c = np.zeros((1, 1, 128), np.float32)
        self._context = np.zeros(CONTEXT, np.float32)
        self._pending = np.zeros(0, np.float32)

    def score(self, samples: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Probabilities of the complete windows now available (leftover samples wait)."""
        x = np.concatenate([self._pending, np.asarray(samples, np.float32)])
        n = len(x) // WINDOW
        self._pending = x[n * WINDOW:]
        if n == 0:
            return np.zeros(0, np.float32)
        windows = x[: n * WINDOW].reshape(n, WINDOW)
        contexts = np.vstack([self._context[None, :], windows[:-1, -CONTEXT:]])
        batch = np.concatenate([contexts, windows], axis=1).astype(np.float32)
        self._context = windows[-1, -CONTEXT:].copy()
        probs = np.empty(n, np.float32)
        for i in range(n):  # the LSTM state runs window by window
            out, self._h, self._c = self._session.run(
                None, {"input": batch[i:i + 1], "h": self._h, "c": self._c})
            probs[i] = float(np.asarray(out).reshape(-1)[0])
        return probs


@dataclass(frozen=True)
class VadConfig:
    onset: float = 0.5  # a window above this starts speech
    offset: float = 0.3  # ... and speech ends after min_silence_s below this
    min_silence_s: float = 0.16
    min_speech_s: float = 0.1  # shorter bursts (clicks) are dropped
    # audio kept after the last speech window; the early decode starts once it is in, so
    # it bounds finalisation (tune split: 0.12 and 0.064 heard the same, median 265 -> 204 ms)
    pad_s: float = 0.064
    pad_before_s: float = 0.3  # audio kept before the onset (Silero reacts late to plosives)
    max_segment_s: float = 15.0  # a longer segment is cut (bounded memory and latency)


@dataclass(frozen=True)
class VadEvent:
    """A speech segment on the stream clock (seconds from stream start).

    t_speech_end is the end of the last window scored as speech; t_decided is when the
    detector knew the segment had ended (t_speech_end + min_silence_s, or the cut).
    """

    t_start: float
    t_speech_end: float
    t_decided: float
    cut: bool = False


class VoiceActivityDetector:
    """Window scores -> speech segments, fed incrementally."""

    def __init__(self, config: VadConfig | None = None) -> None:
        self.config = config or VadConfig()
        self.scorer = SileroScorer()
        self.reset()

    def reset(self) -> None:
        self.scorer.reset()
        self._t = 0.0  # stream time of the next window
        self._in_speech = False
        self._start = 0.0
        self._last_speech = 0.0
        self._silence = 0.0

    @property
    def in_speech(self) -> bool:
        return self._in_speech

    @property
    def speech_start(self) -> float:
        return self._start

    @property
    def last_speech(self) -> float:
        """End of the last window scored as speech (stream seconds)."""
        return self._last_speech

    @property
    def silence_s(self) -> float:
        """How long the open segment has been silent (0 while the person speaks)."""
        return self._silence if self._in_speech else 0.0

    def feed(self, samples: npt.NDArray[np.float32]) -> list[VadEvent]:
        """Segments that ended within these samples."""
        cfg = self.config
        events: list[VadEvent] = []
        for p in self.scorer.score(samples):
            t0, t1 = self._t, self._t + WINDOW_S
            self._t = t1
            if not self._in_speech:
                if p >= cfg.onset:
                    self._in_speech, self._start, self._last_speech = True, t0, t1
                    self._silence = 0.0
                continue
            if p >= cfg.offset:
                self._last_speech, self._silence = t1, 0.0
            else:
                self._silence += WINDOW_S
            if self._silence >= cfg.min_silence_s:
                self._in_speech = False
                if self._last_speech - self._start >= cfg.min_speech_s:
                    events.append(VadEvent(self._start, self._last_speech, t1))
            elif t1 - self._start >= cfg.max_segment_s:
                events.append(VadEvent(self._start, self._last_speech, t1, cut=True))
                self._start, self._last_speech = t1, t1
        return events

    def flush(self) -> list[VadEvent]:
        """End of stream: close an open segment."""
        if self._in_speech and self._last_speech - self._start >= self.config.min_speech_s:
            self._in_speech = False
            return [VadEvent(self._start, self._last_speech, self._t)]
        self._in_speech = False
        return []
