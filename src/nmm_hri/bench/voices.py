"""Commands written the way people talk, spoken by many voices, end to end.

The texts are the hand-written language corpus (``corpus/language``, with the objects each
item points at); each is spoken by espeak-ng voices and variants (accents, ages, sexes,
120-200 words per minute) or Piper, in fragments split where the writer put a pause, and
heard clean or through one condition: room reverb, a 300-3400 Hz cheap-microphone band,
pink or brown noise at 10-20 dB, or a "kitchen" of all three. The recogniser's final words
(with their times) and the pointing rays (timed on the true words) go through
understanding, fusion and the planner, and the outcome is scored as ``bench language``
scores it: correct, asked, refused, wrong. The same item read from its text is scored too,
so a wrong program that the words alone would not have made is counted apart
(``wrong_from_speech``): the speech stage's own share of the danger.

Voices are split: ``tune`` voices speak the tuning texts, ``heldout`` voices (never used to
choose a setting; the ten voices the speech issue was measured with) speak the held-out
texts. Keyword accuracy is reported as in ``bench speech``.
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.bench.language import _say, compile_item, read_jsonl, score
from nmm_hri.bench.speech import _align, _meaning
from nmm_hri.bench.speech_real import _reliability
from nmm_hri.messages import Verdict, Word
from nmm_hri.pipeline import doubtful_words, was_repaired
from nmm_hri.speech.audio import SAMPLE_RATE_HZ, ArraySource, resample
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.repair import VocabularyRepair
from nmm_hri.speech.stream import StreamingRecogniser
from nmm_hri.speech.tts import synthesise

TUNE_VOICES = ("espeak:en-us+m2", "espeak:en+f1", "espeak:en-gb-scotland+f4",
               "espeak:en-029+m5", "espeak:en-us-nyc+m1", "espeak:en-gb-x-gbclan+f2",
               "espeak:en-gb-x-gbcwmd+f5", "espeak:en-gb-x-rp+m6", "espeak:en+grandma",
               "espeak:en-us+Andy", "piper")
HELDOUT_VOICES = ("espeak:en-gb-x-rp+f3", "espeak:en-us+m7", "espeak:en-gb-scotland+m3",
                  "espeak:en-029+f2", "espeak:en-us-nyc+f4", "espeak:en-gb-x-gbclan+grandpa",
                  "espeak:en-gb-x-gbcwmd+m4", "espeak:en+klatt", "espeak:en-us+aunty",
                  "espeak:en-us+f5")
WPM = (120, 160, 200)
CONDITIONS = ("reverb", "band", "pink", "brown", "kitchen")
BASE_WPM = 165  # espeak's rate 1.0 in tts.py
PARTS = {"tune": ("tune.jsonl", "tune2.jsonl", "tune3.jsonl"), "heldout": ("heldout.jsonl",)}


# ------------------------------------------------------------------ what the room does
def _noise(kind: str, n: int, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Pink (1/f) or brown (1/f^2) noise, unit RMS."""
    spectrum = np.fft.rfft(rng.normal(size=n))
    f = np.maximum(np.fft.rfftfreq(n, 1 / SAMPLE_RATE_HZ), 20.0)
    spectrum /= np.sqrt(f) if kind == "pink" else f
    x = np.fft.irfft(spectrum, n)
    return x / max(float(np.sqrt(np.mean(x ** 2))), 1e-12)


def _reverb(x: npt.NDArray[np.float64], rng: np.random.Generator, rt60_s: float = 0.45
            ) -> npt.NDArray[np.float64]:
    """A room: the direct sound plus an exponentially decaying noise tail."""
    t = np.arange(int(rt60_s * SAMPLE_RATE_HZ)) / SAMPLE_RATE_HZ
    ir = rng.normal(size=len(t)) * np.exp(-6.9 * t / rt60_s) * 0.25
    ir[0] = 1.0
    n = len(x) + len(ir) - 1
    y: npt.NDArray[np.float64] = np.fft.irfft(np.fft.rfft(x, n) * np.fft.rfft(ir, n), n)
    y = y[: len(x)]
    return y * (float(np.max(np.abs(x))) / max(float(np.max(np.abs(y))), 1e-12))


def _band(x: npt.NDArray[np.float64], lo: float = 300.0, hi: float = 3400.0
          ) -> npt.NDArray[np.float64]:
    spectrum = np.fft.rfft(x)
    f = np.fft.rfftfreq(len(x), 1 / SAMPLE_RATE_HZ)
    spectrum[(f < lo) | (f > hi)] = 0
    return np.fft.irfft(spectrum, len(x))


def degrade(samples: npt.NDArray[np.float32], condition: str, rng: np.random.Generator
            ) -> npt.NDArray[np.float32]:
    """One listening condition: clean, reverb, band, pink, brown or kitchen."""
    x = samples.astype(np.float64)
    speech_rms = float(np.sqrt(np.mean(x[np.abs(x) > 1e-4] ** 2))) if np.any(x) else 0.0
    if condition in ("reverb", "kitchen"):
        x = _reverb(x, rng)
    if condition in ("band", "kitchen"):
        x = _band(x)
    if condition in ("pink", "brown", "kitchen"):
        snr_db = float(rng.uniform(10, 20))
        kind = "pink" if condition == "kitchen" else condition
        x = x + _noise(kind, len(x), rng) * speech_rms / 10 ** (snr_db / 20)
    elif condition != "clean" and condition not in CONDITIONS:
        raise ValueError(f"no condition {condition!r}; conditions: clean, "
                         f"{', '.join(CONDITIONS)}")
    peak = float(np.max(np.abs(x))) if len(x) else 0.0
    out: npt.NDArray[np.float32] = (x / peak * 0.7 if peak > 0.7 else x).astype(np.float32)
    return out


# ------------------------------------------------------------------ speaking an item
def speak_item(item: dict[str, Any], voice: str, wpm: int
               ) -> tuple[npt.NDArray[np.float32], list[tuple[str, str | None, float, float]]]:
    """The item's words spoken in fragments (a pause where the writer put one): audio at
    16 kHz and (word, pointed object, t_start, t_end) for each written word."""
    said = _say(str(item["say"]))
    fragments: list[list[tuple[str, str | None]]] = []
    gaps: list[float] = []
    for word, target, pause in said:
        if not fragments or pause > 0:
            if fragments:
                gaps.append(pause + 0.08)
            fragments.append([])
        fragments[-1].append((re.sub(r"[^\w'°-]", "", word) or word, target))
    texts = [" ".join(w for w, _ in f) for f in fragments]
    res = synthesise(" | ".join(texts), voice=voice, rate=wpm / BASE_WPM, gaps_s=gaps or 0.35)
    samples = resample(res.samples, res.sample_rate_hz)
    # the synthesiser's word times, fragment by fragment, onto the written words. It may
    # speak a fragment as more or fewer words than were written ("oops", "t'table"): each
    # fragment's own count keeps a later fragment's words, and the pointing timed on them,
    # from being lost or shifted.
    truth: list[tuple[str, str | None, float, float]] = []
    spoken = list(res.words)
    k = 0
    for frag, n in zip(fragments, res.fragment_words, strict=True):
        mine = spoken[k:k + n]
        k += n
        for i, (w, target) in enumerate(frag):
            if mine:
                wt = mine[min(len(mine) - 1, i * len(mine) // len(frag))]
                truth.append((w, target, wt.t_start, wt.t_end))
    return samples, truth


def _session(item: dict[str, Any], scenes: dict[str, Any],
             truth: list[tuple[str, str | None, float, float]]) -> dict[str, Any]:
    """The item's session (scene, holding, pointing) with rays timed on the spoken words."""
    from nmm_hri.bench.language import ELBOW, RAY_HZ, _ray_towards

    session = compile_item(item, scenes)
    by_id = {o["id"]: o for o in scenes[item["scene"]]}
    rng = np.random.default_rng(0)
    rays: list[dict[str, Any]] = []
    for _, target, t0, t1 in truth:
        if target is None:
            continue
        k0, k1 = int(np.ceil((t0 - 0.3) * RAY_HZ)), int(np.floor((t1 + 0.5) * RAY_HZ))
        rays.extend({"t": round(k / RAY_HZ, 4), "origin": list(ELBOW),
                     "direction": _ray_towards(by_id[target]["position"], rng)}
                    for k in range(max(k0, 0), k1 + 1))
    rays.sort(key=lambda r: r["t"])
    session["rays"] = rays
    return session


# ------------------------------------------------------------------ the benchmark
def _thresholds(runs: list[tuple[str, float, bool]], n: int) -> list[dict[str, Any]]:
    """What reading back would do at each threshold, over the verified programs: the share
    of all runs still acted on wrongly, and the share of right programs asked about."""
    out: list[dict[str, Any]] = []
    for below in (0.0, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.8):
        for repaired in (False, True):
            asked = [(got, c < below or (repaired and r)) for got, c, r in runs]
            out.append({"below": below, "repaired_too": repaired,
                        "wrong_acted": round(sum(g == "wrong" and not a for g, a in asked)
                                             / max(n, 1), 4),
                        "right_asked": round(sum(g == "correct" and a for g, a in asked)
                                             / max(n, 1), 4)})
    return out


def _keywords(context: SpeechContext, words: list[Word]) -> list[str]:
    return [_meaning(context, w.text) for w in words if context.keyword_kind(w.text)]


def run_voices_bench(corpus_dir: str | Path = "corpus/language", part: str = "heldout",
                     per_voice: int = 10, conditions: tuple[str, ...] = ("clean", *CONDITIONS),
                     planner_name: str = "rules", seed: int = 0, backend: str = "default",
                     progress: Callable[[str], None] | None = None,
                     errors_kept: int = 0, voices: Sequence[str] | None = None
                     ) -> dict[str, Any]:
    """Each voice of the part speaks ``per_voice`` items, each clean and through one
    condition; scored end to end and by keywords."""
    from nmm_hri.pipeline import interpret
    from nmm_hri.planning.llm.config import make_planner
    from nmm_hri.session.format import loads_session

    if part not in PARTS:
        raise ValueError(f"part must be one of {sorted(PARTS)}")
    root = Path(corpus_dir)
    scenes = json.loads((root / "scenes.json").read_text(encoding="utf-8"))["scenes"]
    items = [it for name in PARTS[part] for it in read_jsonl(root / name)]
    voices = tuple(voices or (TUNE_VOICES if part == "tune" else HELDOUT_VOICES))
    rng = np.random.default_rng(seed)
    planner = make_planner(planner_name)
    context = SpeechContext()
    repair = VocabularyRepair(context)
    groups: dict[str, Counter[str]] = defaultdict(Counter)
    kw: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    errors: list[dict[str, Any]] = []
    calibration: list[tuple[float, bool, bool]] = []
    read_back_rule: list[tuple[str, float, bool]] = []  # (outcome, least sure word, repaired)
    wall = audio_s = 0.0
    order = rng.permutation(len(items))
    cursor = 0
    for voice in voices:
        for _ in range(per_voice):
            item = items[int(order[cursor % len(items)])]
            cursor += 1
            wpm = int(rng.choice(WPM))
            clean, truth = speak_item(item, voice, wpm)
            session = loads_session(json.dumps(_session(item, scenes, truth)))
            text_outcome = interpret(session.words, session.rays, session.scene,
                                     planner=planner)
            by_text = score(item["expect"], session.scene.holding, text_outcome.verdict,
                            text_outcome.intention)
            # clean (when listed) and one of the other conditions, drawn per item
            others = [c for c in conditions if c != "clean"]
            heard_as = (["clean"] if "clean" in conditions else []) + \
                ([str(rng.choice(others))] if others else [])
            for cond in heard_as:
                audio = degrade(clean, cond, rng)
                rec = StreamingRecogniser(backend, context)
                t0 = time.perf_counter()
                words = [e.word for e in rec.run(ArraySource(audio).chunks()) if e.final]
                wall += time.perf_counter() - t0
                audio_s += len(audio) / SAMPLE_RATE_HZ
                outcome = interpret(words, session.rays, session.scene, planner=planner)
                got = score(item["expect"], session.scene.holding, outcome.verdict,
                            outcome.intention)
                got = "correct" if got == "infeasible" else got
                if outcome.verdict is Verdict.OK:
                    used = doubtful_words(outcome.sequence, below=math.inf)  # all of them
                    read_back_rule.append((got, min((w.confidence for w in used), default=1.0),
                                           any(was_repaired(w) for w in used)))
                if outcome.read_back is not None and got in ("correct", "wrong"):
                    got = "asked"  # read back before it runs: a question, not an action
                ref = repair.repair([Word(w, a, b, 1.0, w) for w, _, a, b in truth])
                errs, pairs = _align(_keywords(context, ref), _keywords(context, words))
                # each heard keyword: its confidence, whether repair changed it, right or not
                matched = {j for _, j in pairs}
                heard_kw = [w for w in words if context.keyword_kind(w.text)]
                calibration.extend((w.confidence, was_repaired(w), j in matched)
                                   for j, w in enumerate(heard_kw))
                group = "clean" if cond == "clean" else "degraded"
                for g in dict.fromkeys((group, cond, f"voice:{voice}")):
                    groups[g][got] += 1
                    groups[g]["n"] += 1
                    groups[g]["wrong_from_speech"] += got == "wrong" and by_text != "wrong"
                    kw[g][0] += errs
                    kw[g][1] += len(_keywords(context, ref))
                if got != by_text and len(errors) < errors_kept:
                    errors.append({"id": item["id"], "voice": voice, "condition": cond,
                                   "say": item["say"], "by_text": by_text, "by_speech": got,
                                   "heard": " ".join(w.raw or w.text for w in words),
                                   "reason": outcome.reason, "read_back": outcome.read_back})
        if progress:
            progress(f"voices {part}: {voice} done")

    def summary(c: Counter[str], k: list[int]) -> dict[str, Any]:
        n = max(c["n"], 1)
        return {"n": c["n"], **{key: round(c[key] / n, 4) for key in
                                ("correct", "asked", "refused", "wrong", "wrong_from_speech")},
                "keyword_accuracy": round(1 - k[0] / max(k[1], 1), 4)}

    return {
        "part": part, "voices": list(voices), "per_voice": per_voice, "planner": planner_name,
        **{g: summary(groups[g], kw[g]) for g in ("clean", "degraded")},
        "per_condition": {g: summary(groups[g], kw[g]) for g in conditions if g in groups},
        "per_voice_result": {v: summary(groups[f"voice:{v}"], kw[f"voice:{v}"])
                             for v in voices},
        "realtime_factor": round(wall / max(audio_s, 1e-9), 4),
        "keyword_reliability": _reliability([(c, ok) for c, _, ok in calibration]),
        "repaired_keywords": {"n": sum(r for _, r, _ in calibration),
                              "right": round(sum(ok for _, r, ok in calibration if r)
                                             / max(sum(r for _, r, _ in calibration), 1), 4)},
        "read_back_thresholds": _thresholds(read_back_rule, sum(g["n"] for k, g in groups.items()
                                                                if k in ("clean", "degraded"))),
        "errors_sample": errors,
        "cpu_count": os.cpu_count(), "load_avg_1min": round(os.getloadavg()[0], 2),
    }
