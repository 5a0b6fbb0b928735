"""Streaming recognition: audio chunks in, partial then final :class:`Word` events out.

The :class:`StreamingRecogniser` runs the VAD on every chunk. While the person speaks it
may decode the speech so far (partial words, ``final=False``, replaced by later events);
when the VAD sees the pause that ends a fragment it decodes the fragment, re-times the
words by forced alignment (Whisper backends), repairs them against the vocabulary, and
emits them as final. Times are on the session clock (the chunks' ``t``). A non-streaming
backend decodes the fragment early, once its trailing pad of silence has arrived, while the
VAD waits out the rest of its hangover; if the person goes on speaking, that is discarded.

Bounded memory: only the current segment (at most ``VadConfig.max_segment_s``) and a short
pre-roll are buffered, so a 10-minute recording streams in constant memory.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import AudioChunk, Word
from nmm_hri.speech.align import get_aligner, spoken_tokens
from nmm_hri.speech.audio import SAMPLE_RATE_HZ, AudioError, resample, to_mono
from nmm_hri.speech.backends import (
    Backend,
    HeardFragment,
    HearingBackend,
    RawWord,
    StreamingBackend,
    get_backend,
)
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.repair import VocabularyRepair
from nmm_hri.speech.vad import VadConfig, VadEvent, VoiceActivityDetector

MAX_HEARD = 8  # earlier fragments kept as context (the backend uses those that fit)


@dataclass(frozen=True)
class WordEvent:
    """A word the recogniser is sure of (final) or still revising (partial)."""

    word: Word
    final: bool
    segment: int  # index of the speech segment it belongs to


@dataclass(frozen=True)
class SegmentReport:
    """Diagnostics of one decoded segment (all times on the session clock)."""

    index: int
    t_start: float
    t_speech_end: float
    t_decided: float  # when the VAD knew the fragment was over
    decode_s: float  # wall time spent decoding, aligning and repairing it
    n_words: int
    cut: bool = False
    t_ready: float | None = None  # decoded ahead of the decision: when its words were ready

    @property
    def finalize_latency_s(self) -> float:
        """End of speech to final words: VAD hangover + decoding time, or, for a fragment
        decoded during the hangover, whichever of the two finished later."""
        if self.t_ready is not None:
            return max(self.t_decided, self.t_ready) - self.t_speech_end
        return (self.t_decided - self.t_speech_end) + self.decode_s


@dataclass(frozen=True)
class StreamConfig:
    vad: VadConfig = field(default_factory=VadConfig)
    partial_every_s: float | None = None  # decode the open segment this often (None: never)
    align: bool = True  # re-time Whisper words by forced alignment
    min_confidence: float = 0.0  # final words below this are dropped
    context_reset_s: float = 3.0  # a longer pause starts a new utterance (prompt context)
    incremental: bool = True  # feed a streaming backend (sphinx) while the person speaks
    # Decode a fragment as soon as its trailing pad of silence has arrived, while the VAD
    # waits out the rest of its hangover; kept if the person does not go on speaking.
    early_decode: bool = True


class StreamingRecogniser:
    def __init__(self, backend: str | Backend = "default", context: SpeechContext | None = None,
                 config: StreamConfig | None = None) -> None:
        self.backend = get_backend(backend) if isinstance(backend, str) else backend
        self.context = context or SpeechContext()
        self.config = config or StreamConfig()
        self.repair = VocabularyRepair(self.context)
        self.vad = VoiceActivityDetector(self.config.vad)
        self.reports: list[SegmentReport] = []
        self._t0: float | None = None  # session time of stream sample 0
        self._buffer = np.zeros(0, np.float32)
        self._buffer_t = 0.0  # stream time of _buffer[0]
        self._segment = 0
        self._last_partial = 0.0
        # the backend's optional capabilities, typed (None: it has not got them)
        self._stream: StreamingBackend | None = self.backend \
            if self.config.incremental and isinstance(self.backend, StreamingBackend) else None
        self._streaming = self._stream is not None
        self._history: list[Word] = []  # final words of the current utterance (context)
        # the current utterance's fragments, for a backend that hears them again as context
        self._heard: list[HeardFragment] = []
        self._hearing: HearingBackend | None = self.backend \
            if getattr(self.backend, "audio_context", False) \
            and isinstance(self.backend, HearingBackend) else None
        self._audio_context = self._hearing is not None
        self._stream_t0: float | None = None  # stream time the open backend stream began
        self._fed_until = 0.0
        self._prev_end = -1e9  # stream time where the last decoded segment's audio ended
        # early decode of the open segment:
        # (speech start, last speech, words, decode_s, t_ready, fragment heard)
        self._early: tuple[float, float, list[Word], float, float,
                           HeardFragment | None] | None = None

    # ----------------------------------------------------------------- input
    def feed(self, chunk: AudioChunk) -> list[WordEvent]:
        samples = np.asarray(chunk.samples, np.float32)
        if chunk.sample_rate_hz != SAMPLE_RATE_HZ:
            samples = resample(to_mono(samples), chunk.sample_rate_hz)
        samples = np.nan_to_num(samples, nan=0.0, posinf=1.0, neginf=-1.0)
        if self._t0 is None:
            self._t0 = chunk.t
        self._buffer = np.concatenate([self._buffer, samples])
        events: list[WordEvent] = []
        for seg in self.vad.feed(samples):
            events.extend(self._finalise(seg))
        if self._streaming and self.vad.in_speech:
            events.extend(self._feed_stream())
        elif self._stream_t0 is None and self.config.early_decode and self.vad.in_speech \
                and self.vad.silence_s >= self.config.vad.pad_s:
            self._decode_early()
        elif self._stream_t0 is not None:  # a burst too short to be speech: discard it
            self._abort_stream()
        elif self.config.partial_every_s and self.vad.in_speech:
            now = self._buffer_t + len(self._buffer) / SAMPLE_RATE_HZ
            if now - max(self._last_partial, self.vad.speech_start) >= self.config.partial_every_s:
                self._last_partial = now
                events.extend(self._partial(now))
        self._trim()
        return events

    def flush(self) -> list[WordEvent]:
        """End of stream: finalise an open segment."""
        events: list[WordEvent] = []
        for seg in self.vad.flush():
            events.extend(self._finalise(seg))
        if self._stream_t0 is not None:
            self._abort_stream()
        return events

    def _abort_stream(self) -> None:
        assert self._stream is not None  # a stream is open only on a streaming backend
        self._stream.end_stream()
        self._stream_t0 = None

    def run(self, chunks: Iterable[AudioChunk]) -> Iterator[WordEvent]:
        for chunk in chunks:
            yield from self.feed(chunk)
        yield from self.flush()

    # ----------------------------------------------------------------- decoding
    def _slice(self, t_from: float, t_to: float) -> tuple[npt.NDArray[np.float32], float]:
        a = max(0, int(round((t_from - self._buffer_t) * SAMPLE_RATE_HZ)))
        b = max(a, int(round((t_to - self._buffer_t) * SAMPLE_RATE_HZ)))
        return self._buffer[a:b], self._buffer_t + a / SAMPLE_RATE_HZ

    def _decode(self, t_from: float, t_to: float, align: bool
                ) -> tuple[list[Word], HeardFragment | None]:
        """Final words of the audio in [t_from, t_to], and the fragment as heard (audio and
        reading, the context of the utterance's next fragments)."""
        audio, t_audio = self._slice(t_from, t_to)
        if len(audio) < SAMPLE_RATE_HZ * 0.1:
            return [], None
        peak = float(np.max(np.abs(audio)))
        if peak < 1e-4:  # digital silence: nothing to hear
            return [], None
        assert self._t0 is not None
        if self._history and t_from + self._t0 - self._history[-1].t_end > \
                self.config.context_reset_s:
            self._history.clear()
            self._heard.clear()
        previous = " ".join(w.raw or w.text for w in self._history[-12:])
        heard: HeardFragment | None = None
        if self._hearing is not None:
            raw, free = self._hearing.recognise_heard(audio, self.context, previous,
                                                      tuple(self._heard))
            heard = HeardFragment(audio.copy(), free) if raw and free else None
        else:
            raw = self.backend.recognise(audio, self.context, previous)
        if align and self.config.align and raw and not self.backend.name.startswith("sphinx"):
            raw = _retime(audio, raw)
        assert self._t0 is not None
        offset = self._t0 + t_audio
        words = [Word(r.text, offset + r.t_start, offset + max(r.t_end, r.t_start),
                      r.confidence, r.text) for r in raw]
        return ([w for w in self.repair.repair(words)
                 if w.confidence >= self.config.min_confidence], heard)

    def _segment_start(self, t_onset: float) -> float:
        """Where a segment's audio starts: the pre-roll, but not into the previous segment."""
        return max(t_onset - self.config.vad.pad_before_s, self._prev_end)

    def _feed_stream(self) -> list[WordEvent]:
        """Push new audio of the open segment into a streaming backend; partial words."""
        backend = self._stream
        assert backend is not None
        now = self._buffer_t + len(self._buffer) / SAMPLE_RATE_HZ
        if self._stream_t0 is None:
            self._stream_t0 = max(self._buffer_t, self._segment_start(self.vad.speech_start))
            self._fed_until = self._stream_t0
            backend.start_stream(self.context)
        audio, _ = self._slice(self._fed_until, now)
        self._fed_until = now
        text = backend.feed_stream(audio) if len(audio) else ""
        every = self.config.partial_every_s
        if not every or not text or now - self._last_partial < every:
            return []
        self._last_partial = now
        assert self._t0 is not None
        t0 = self._t0 + self._stream_t0
        tokens = text.split()
        span = (now - self._stream_t0) / max(len(tokens), 1)
        return [WordEvent(Word(t, t0 + i * span, t0 + (i + 1) * span, 0.5, t), False,
                          self._segment) for i, t in enumerate(tokens)]

    def _end_stream(self, seg: VadEvent) -> list[Word]:
        assert self._stream_t0 is not None and self._t0 is not None
        end = seg.t_speech_end + self.config.vad.pad_s
        audio, _ = self._slice(self._fed_until, end)
        assert self._stream is not None
        if len(audio):
            self._stream.feed_stream(audio)
        raw = self._stream.end_stream()
        offset = self._t0 + self._stream_t0
        self._stream_t0 = None
        words = [Word(r.text, offset + r.t_start, offset + max(r.t_end, r.t_start),
                      r.confidence, r.text) for r in raw]
        return [w for w in self.repair.repair(words) if w.confidence >= self.config.min_confidence]

    def _decode_early(self) -> None:
        vad = self.vad
        key = (vad.speech_start, vad.last_speech)
        if self._early is not None and self._early[:2] == key:
            return
        start = time.perf_counter()
        words, heard = self._decode(self._segment_start(vad.speech_start),
                                    vad.last_speech + self.config.vad.pad_s, align=True)
        decode_s = time.perf_counter() - start
        now = self._buffer_t + len(self._buffer) / SAMPLE_RATE_HZ
        self._early = (*key, words, decode_s, now + decode_s, heard)

    def _finalise(self, seg: VadEvent) -> list[WordEvent]:
        pad = self.config.vad.pad_s
        early, self._early = self._early, None
        t_ready: float | None = None
        heard: HeardFragment | None = None
        start = time.perf_counter()
        if self._stream_t0 is not None:
            words = self._end_stream(seg)
        elif early is not None and early[:2] == (seg.t_start, seg.t_speech_end):
            words, t_ready, heard = early[2], early[4], early[5]
        else:
            words, heard = self._decode(self._segment_start(seg.t_start),
                                        seg.t_speech_end + pad, align=True)
        self._prev_end = seg.t_speech_end + pad
        decode_s = early[3] if early is not None and t_ready is not None else \
            time.perf_counter() - start
        assert self._t0 is not None
        self.reports.append(SegmentReport(
            self._segment, self._t0 + seg.t_start, self._t0 + seg.t_speech_end,
            self._t0 + seg.t_decided, decode_s, len(words), seg.cut,
            None if t_ready is None else self._t0 + t_ready))
        events = [WordEvent(w, True, self._segment) for w in words]
        self._history.extend(words)
        if heard is not None and self._audio_context:
            self._heard = [*self._heard[-(MAX_HEARD - 1):], heard]
        self._segment += 1
        # drop what is decoded (keep the pre-roll for the next onset)
        self._drop_before(seg.t_speech_end)
        return events

    def _partial(self, now: float) -> list[WordEvent]:
        words, _ = self._decode(self._segment_start(self.vad.speech_start), now, align=False)
        return [WordEvent(w, False, self._segment) for w in words]

    def _drop_before(self, t: float) -> None:
        n = int((t - self._buffer_t) * SAMPLE_RATE_HZ)
        if n > 0:
            self._buffer = self._buffer[n:]
            self._buffer_t += n / SAMPLE_RATE_HZ

    def _trim(self) -> None:
        """Keep the open segment (if any) and a pre-roll; bound the buffer."""
        cfg = self.config.vad
        end = self._buffer_t + len(self._buffer) / SAMPLE_RATE_HZ
        pre = cfg.pad_before_s + 0.05
        keep_from = self.vad.speech_start - pre if self.vad.in_speech else end - pre
        keep_from = max(keep_from, end - cfg.max_segment_s - pre - cfg.pad_s)
        self._drop_before(keep_from)


def _retime(audio: npt.NDArray[np.float32], raw: list[RawWord]) -> list[RawWord]:
    aligner = get_aligner()
    if aligner is None:
        return raw
    per_word = [spoken_tokens(r.text) for r in raw]
    tokens = [t for ts in per_word for t in ts]
    spans = aligner.align(audio, tokens)
    if spans is None:
        return raw
    out: list[RawWord] = []
    k = 0
    for r, ts in zip(raw, per_word, strict=True):
        mine = [s for s in spans[k:k + len(ts)] if not math.isnan(s[0])]
        k += len(ts)
        if mine:
            out.append(RawWord(r.text, mine[0][0], mine[-1][1], r.confidence))
        else:
            out.append(r)
    return out


def recognise_samples(samples: npt.NDArray[np.float32], t_start: float = 0.0,
                      backend: str | Backend = "default", context: SpeechContext | None = None,
                      config: StreamConfig | None = None,
                      sample_rate_hz: int = SAMPLE_RATE_HZ) -> tuple[list[Word],
                                                                     list[SegmentReport]]:
    """Final words of a whole recording (streamed through VAD and ASR) and segment reports."""
    from nmm_hri.speech.audio import ArraySource

    x = np.asarray(samples, np.float32)
    if x.size == 0:
        raise AudioError("no samples to recognise")
    rec = StreamingRecogniser(backend, context, config)
    words = [e.word for e in rec.run(ArraySource(x, t_start, sample_rate_hz).chunks())
             if e.final]
    return words, rec.reports
