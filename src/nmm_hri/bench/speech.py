"""Speech benchmark on the held-out part of the generated corpus.

Per backend: keyword_accuracy (action, class, colour, pronoun, metric, number and closing
words after repair: 1 - (S + D + I) / N over the keyword sequences, so an invented command
word costs as much as a missed one), wer (raw transcript vs the spoken words),
pronoun_time_error_ms_median (|recognised - true| pronoun start), finalize_latency_ms_p95
(end of speech -> final words: the VAD's hangover plus decoding, per fragment),
realtime_factor (processing wall time / audio duration), and the same per SNR.
"""

from __future__ import annotations

import os
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nmm_hri.messages import Word
from nmm_hri.speech import corpus
from nmm_hri.speech.align import spoken_tokens
from nmm_hri.speech.audio import SAMPLE_RATE_HZ, ArraySource, load_audio
from nmm_hri.speech.backends import DEFAULT_BACKEND, get_backend
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.repair import VocabularyRepair
from nmm_hri.speech.stream import StreamingRecogniser

BENCH_BACKENDS = ("whisper-tiny", "whisper-base", "whisper-tiny-fast", "sphinx")


def _align(ref: Sequence[str], hyp: Sequence[str]) -> tuple[int, list[tuple[int, int]]]:
    """Edit distance and the matched (ref index, hyp index) pairs of equal tokens."""
    n, m = len(ref), len(hyp)
    d = np.zeros((n + 1, m + 1), int)
    d[:, 0] = np.arange(n + 1)
    d[0, :] = np.arange(m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = min(d[i - 1, j] + 1, d[i, j - 1] + 1,
                          d[i - 1, j - 1] + (ref[i - 1] != hyp[j - 1]))
    pairs: list[tuple[int, int]] = []
    i, j = n, m
    while i > 0 and j > 0:
        if d[i, j] == d[i - 1, j - 1] + (ref[i - 1] != hyp[j - 1]):
            if ref[i - 1] == hyp[j - 1]:
                pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif d[i, j] == d[i - 1, j] + 1:
            i -= 1
        else:
            j -= 1
    return int(d[n, m]), pairs[::-1]


class _Tally:
    def __init__(self) -> None:
        self.kw_err = 0
        self.kw_n = 0
        self.word_err = 0
        self.word_n = 0
        self.pronoun_err_s: list[float] = []
        self.items = 0
        self.exact = 0

    def summary(self) -> dict[str, Any]:
        return {
            "items": self.items,
            "keyword_accuracy": round(1.0 - self.kw_err / max(self.kw_n, 1), 4),
            "keywords": self.kw_n,
            "wer": round(self.word_err / max(self.word_n, 1), 4),
            "pronoun_time_error_ms_median": (
                round(1000 * float(np.median(self.pronoun_err_s)), 1)
                if self.pronoun_err_s else None),
            "pronouns_timed": len(self.pronoun_err_s),
            "utterances_keyword_exact": round(self.exact / max(self.items, 1), 4),
        }


def _meaning(context: SpeechContext, token: str) -> str:
    """What fusion makes of a keyword: "mug" and "cup" are both the class cup, "grab" and
    "pick" the action pick, "gray" the colour grey; pronouns and numbers stay literal."""
    kind = context.vocab.classify(token)
    if kind is None or token in context.pronoun_words:
        return token
    return f"{kind[0]}:{kind[1]}"


def _snr_key(snr: float | None) -> str:
    return "clean" if snr is None else f"{int(snr)}dB"


def bench_backend(name: str, items: Sequence[tuple[corpus.CorpusItem, Path]],
                  context: SpeechContext, progress: Callable[[str], None] | None = None,
                  errors_kept: int = 15) -> dict[str, Any]:
    backend = get_backend(name)
    repair = VocabularyRepair(context)
    overall = _Tally()
    per_snr: dict[str, _Tally] = defaultdict(_Tally)
    per_voice: dict[str, _Tally] = defaultdict(_Tally)
    latencies: list[float] = []
    wall = 0.0
    audio_s = 0.0
    errors: list[dict[str, Any]] = []
    for k, (item, path) in enumerate(items):
        samples = load_audio(path)
        rec = StreamingRecogniser(backend, context)
        start = time.perf_counter()
        hyp = [e.word for e in rec.run(ArraySource(samples).chunks()) if e.final]
        wall += time.perf_counter() - start
        audio_s += len(samples) / SAMPLE_RATE_HZ
        latencies.extend(r.finalize_latency_s for r in rec.reports)
        truth = [Word(w, a, b, 1.0, w) for w, a, b in item.words]
        ref = repair.repair(truth)
        ref_kw = [w for w in ref if context.keyword_kind(w.text)]
        hyp_kw = [w for w in hyp if context.keyword_kind(w.text)]
        kw_err, pairs = _align([_meaning(context, w.text) for w in ref_kw],
                               [_meaning(context, w.text) for w in hyp_kw])
        ref_raw = [t for w in truth for t in spoken_tokens(w.text)]
        hyp_raw = [t for w in _dedupe_raw(hyp) for t in spoken_tokens(w)]
        word_err, _ = _align(ref_raw, hyp_raw)
        pron = [abs(hyp_kw[j].t_start - ref_kw[i].t_start) for i, j in pairs
                if context.keyword_kind(ref_kw[i].text) == "pronoun"]
        for tally in (overall, per_snr[_snr_key(item.snr_db)], per_voice[item.voice]):
            tally.items += 1
            tally.kw_err += kw_err
            tally.kw_n += len(ref_kw)
            tally.word_err += word_err
            tally.word_n += len(ref_raw)
            tally.pronoun_err_s.extend(pron)
            tally.exact += kw_err == 0
        if kw_err and len(errors) < errors_kept:
            errors.append({"id": item.id, "ref": " ".join(w.text for w in ref_kw),
                           "hyp": " ".join(w.text for w in hyp_kw),
                           "raw": " ".join(_dedupe_raw(hyp))})
        if progress and (k + 1) % 20 == 0:
            progress(f"{name}: {k + 1}/{len(items)}")
    out = overall.summary()
    out.update({
        "finalize_latency_ms_p95": round(1000 * float(np.percentile(latencies, 95)), 1)
        if latencies else None,
        "finalize_latency_ms_median": round(1000 * float(np.median(latencies)), 1)
        if latencies else None,
        "realtime_factor": round(wall / max(audio_s, 1e-9), 4),
        "audio_s": round(audio_s, 1),
        "per_snr": {k: per_snr[k].summary() for k in sorted(per_snr)},
        "per_voice": {k: per_voice[k].summary() for k in sorted(per_voice)},
        "keyword_errors_sample": errors,
    })
    return out


def _dedupe_raw(words: Sequence[Word]) -> list[str]:
    """The raw transcript: one entry per recognised word (merged numbers keep their raw)."""
    out: list[str] = []
    last: str | None = None
    for w in words:
        raw = w.raw if w.raw is not None else w.text
        if raw != last:
            out.append(raw)
        last = raw
    return out


def run_speech_bench(
    backends: Sequence[str] = BENCH_BACKENDS,
    split: str = "heldout",
    seed: int = 0,
    limit: int | None = None,
    generate_if_missing: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Benchmark each backend on one split of the corpus (generated on first use).

    limit: at most this many items, evenly spread over the split (same items per backend).
    Returns {backend: metrics, ..., "default": metrics of DEFAULT_BACKEND, "meta": {...}}.
    """
    try:
        items = list(corpus.load(seed, split=split))
    except FileNotFoundError:
        if not generate_if_missing:
            raise
        corpus.generate(seed=seed)
        items = list(corpus.load(seed, split=split))
    if limit is not None and limit < len(items):
        idx = np.linspace(0, len(items) - 1, limit).round().astype(int)
        items = [items[i] for i in sorted(set(idx.tolist()))]
    context = SpeechContext()
    result: dict[str, Any] = {}
    names = list(dict.fromkeys([*backends, DEFAULT_BACKEND]))
    for name in names:
        result[name] = bench_backend(name, items, context, progress)
    result["default"] = {"backend": DEFAULT_BACKEND, **result[DEFAULT_BACKEND]}
    result["meta"] = {
        "split": split, "seed": seed, "items": len(items),
        "cpu_count": os.cpu_count(), "load_avg_1min": round(os.getloadavg()[0], 2),
        "goals": {"keyword_accuracy_at_20dB": 0.98, "pronoun_time_error_ms_median": 100,
                  "finalize_latency_ms_p95": 300, "realtime_factor": 0.3},
    }
    return result
