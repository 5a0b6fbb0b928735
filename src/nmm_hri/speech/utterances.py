"""A microphone that is always on: a continuous stream cut into whole utterances.

Hold-to-talk says where a command begins and ends; with the microphone always open the
voice-activity detector (speech/vad.py, Silero) has to. Speech opens an utterance; it closes
after `end_silence_s` of silence, long enough that a hesitation inside a command ("pour it
into... the green bowl") does not split it, short enough that the robot answers soon after
the person stops. Each closed utterance is given whole (with a little audio from before the
detector's onset, which reacts late to plosives) to the command recogniser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.speech.audio import SAMPLE_RATE_HZ
from nmm_hri.speech.vad import VadConfig, VoiceActivityDetector


@dataclass(frozen=True)
class UtteranceConfig:
    # a pause longer than this ends the utterance: the corpus's long hesitations are about
    # 0.4-0.8 s, and fusion itself waits 1.5 s before closing a command more could attach to
    end_silence_s: float = 1.0
    min_speech_s: float = 0.25  # a cough or a click is no utterance
    pad_before_s: float = 0.3  # audio kept from before the onset
    max_utterance_s: float = 20.0  # a longer one is cut (bounded memory and decode time)

    def __post_init__(self) -> None:
        for name in ("end_silence_s", "min_speech_s", "max_utterance_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"UtteranceConfig.{name} must be > 0 s, got "
                                 f"{getattr(self, name)!r}")
        if self.pad_before_s < 0:
            raise ValueError(f"UtteranceConfig.pad_before_s must be >= 0 s, got "
                             f"{self.pad_before_s!r}")


@dataclass(frozen=True)
class UtteranceStarted:
    t_start: float  # stream seconds: where the utterance's audio begins (pad included)


@dataclass(frozen=True)
class Utterance:
    t_start: float  # stream seconds of samples[0]
    samples: npt.NDArray[np.float32]
    cut: bool = False  # ended by max_utterance_s, not by a pause

    @property
    def duration_s(self) -> float:
        return len(self.samples) / SAMPLE_RATE_HZ


UtteranceEvent = UtteranceStarted | Utterance


class UtteranceSegmenter:
    """feed(samples) -> the utterances that began and ended in them, in order."""

    def __init__(self, config: UtteranceConfig | None = None) -> None:
        self.config = config or UtteranceConfig()
        cfg = self.config
        self.vad = VoiceActivityDetector(VadConfig(min_silence_s=cfg.end_silence_s,
                                                   min_speech_s=cfg.min_speech_s,
                                                   max_segment_s=cfg.max_utterance_s))
        self.reset()

    def reset(self) -> None:
        """Forget the stream (after hold-to-talk took over, or a gap in the audio)."""
        self.vad.reset()
        self._buffer = np.zeros(0, np.float32)
        self._buffer_t0 = 0.0  # stream seconds of _buffer[0]
        self._t = 0.0  # stream seconds fed so far
        self._open = False

    @property
    def in_utterance(self) -> bool:
        return self._open

    def feed(self, samples: npt.ArrayLike) -> list[UtteranceEvent]:
        x = np.asarray(samples, np.float32).reshape(-1)
        self._buffer = np.concatenate([self._buffer, x])
        self._t += len(x) / SAMPLE_RATE_HZ
        events: list[UtteranceEvent] = []
        for seg in self.vad.feed(x):
            if not self._open:
                events.append(UtteranceStarted(self._start_of(seg.t_start)))
            events.append(self._take(seg.t_start, seg.t_speech_end, seg.cut))
            self._open = seg.cut  # a cut utterance goes on in the next one
        if not self._open and self.vad.in_speech:
            self._open = True
            events.append(UtteranceStarted(self._start_of(self.vad.speech_start)))
        if not self._open:  # keep only what an onset may need from before it
            self._trim(self._t - self.config.pad_before_s - 0.1)
        return events

    def flush(self) -> list[UtteranceEvent]:
        """End of the stream: the open utterance, if any, as it stands."""
        events: list[UtteranceEvent] = []
        for seg in self.vad.flush():
            events.append(self._take(seg.t_start, seg.t_speech_end, False))
        self._open = False
        return events

    def _start_of(self, t_onset: float) -> float:
        return max(self._buffer_t0, t_onset - self.config.pad_before_s)

    def _take(self, t_onset: float, t_end: float, cut: bool) -> Utterance:
        t0 = self._start_of(t_onset)
        i0 = int(round((t0 - self._buffer_t0) * SAMPLE_RATE_HZ))
        i1 = int(round((min(t_end + 0.1, self._t) - self._buffer_t0) * SAMPLE_RATE_HZ))
        utterance = Utterance(t0, self._buffer[i0:max(i0, i1)].copy(), cut)
        self._trim(t_end)
        return utterance

    def _trim(self, t_keep: float) -> None:
        drop = int((t_keep - self._buffer_t0) * SAMPLE_RATE_HZ)
        if drop > 0:
            drop = min(drop, len(self._buffer))
            self._buffer = self._buffer[drop:]
            self._buffer_t0 += drop / SAMPLE_RATE_HZ
