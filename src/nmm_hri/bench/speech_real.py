"""Real recorded voices: spoken commands decoded against their grammar, clean and in noise.

The folder follows the speech-to-intent benchmark's layout (``../shared/data/speech-to-intent``
is one): ``clean/*.flac|wav`` recordings, ``label.json`` (file -> intent and slots), a Rhino
grammar (``*.yaml``) and ``noise_*.flac|wav``. Every recording is decoded clean and mixed
with the noise at each SNR by the benchmark's own rule: the noise excerpt is scaled so that
the ratio of the two maxima of 2048-sample frame energy is the SNR, and the mix is scaled to
a peak of 0.5.

Reported (``real.*``): ``command_acceptance_clean`` and per SNR (the share of recordings whose
best reading has the intent and every slot right, the benchmark's measure),
``command_acceptance_noise_mean`` (over the SNRs), ``slot_accuracy`` (slots right / slots
said, clean), and what the decoder *did*: accepted right, accepted wrong (a command
executed that was not said: the dangerous case), read back, refused; ``latency_ms_p95``
(decode of a whole command); and a reliability table (slot confidence vs how often the
slot was right).

The folder is split in two by a hash of each file name: ``tune`` (settings were chosen on
it) and ``heldout``; ``part`` picks one or ``all``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import NmmHriError
from nmm_hri.speech.audio import load_audio
from nmm_hri.speech.grammar import CommandGrammar
from nmm_hri.speech.intent import IntentConfig, IntentDecoder, Understood

SNRS_DB: tuple[int, ...] = (6, 9, 12, 15, 18, 21, 24)
FRAME = 2048
_AUDIO = (".flac", ".wav")


class RealVoicesError(NmmHriError):
    """A folder that does not have the speech-to-intent layout."""


@dataclass(frozen=True)
class Recording:
    path: Path
    intent: str
    slots: dict[str, str]

    @property
    def part(self) -> str:
        digest = hashlib.sha1(self.path.name.encode()).digest()
        return "tune" if digest[0] % 2 == 0 else "heldout"


@dataclass(frozen=True)
class RealVoices:
    recordings: tuple[Recording, ...]
    grammar: CommandGrammar
    noise: npt.NDArray[np.float32] | None


def load_folder(folder: str | Path) -> RealVoices:
    """Recordings, grammar and noise of one folder in the speech-to-intent layout."""
    root = Path(folder)
    if not root.is_dir():
        raise RealVoicesError(f"no folder {root}")
    label_path = root / "label.json"
    clean = root / "clean"
    grammars = sorted(root.glob("*.yaml")) + sorted(root.glob("*.yml"))
    if not label_path.is_file() or not clean.is_dir() or not grammars:
        raise RealVoicesError(
            f"{root}: expected clean/ (recordings), label.json (file -> intent, slots) and a "
            f"grammar *.yaml beside them")
    try:
        labels = json.loads(label_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise RealVoicesError(f"cannot read {label_path}: {exc}") from exc
    recordings: list[Recording] = []
    for path in sorted(p for p in clean.iterdir() if p.suffix in _AUDIO):
        label = labels.get(path.name) or labels.get(path.stem + ".wav") \
            or labels.get(path.stem + ".flac")
        if not isinstance(label, dict) or "intent" not in label:
            raise RealVoicesError(f"{label_path}: no intent for {path.name}")
        slots = {k: " ".join(str(v).split()) for k, v in (label.get("slots") or {}).items()}
        recordings.append(Recording(path, str(label["intent"]), slots))
    if not recordings:
        raise RealVoicesError(f"{clean}: no .flac or .wav recordings")
    noises = sorted(p for p in root.glob("noise*") if p.suffix in _AUDIO)
    noise = load_audio(noises[0], max_duration_s=3600) if noises else None
    return RealVoices(tuple(recordings), CommandGrammar.from_yaml(grammars[0]), noise)


def _max_frame_energy(x: npt.NDArray[np.float64]) -> float:
    n = len(x) // FRAME
    if n == 0:
        return float(np.sum(x ** 2))
    return float((x[: n * FRAME].reshape(n, FRAME) ** 2).sum(axis=1).max())


def mix_noise(speech: npt.NDArray[np.float32], noise: npt.NDArray[np.float32], snr_db: float,
              rng: np.random.Generator) -> npt.NDArray[np.float32]:
    """Speech with a random excerpt of the noise at ``snr_db`` (max frame energies), peak 0.5."""
    s = speech.astype(np.float64)
    if len(noise) < len(s):
        noise = np.tile(noise, int(np.ceil(len(s) / len(noise))) + 1)
    start = int(rng.integers(0, len(noise) - len(s) + 1))
    n = noise[start:start + len(s)].astype(np.float64)
    scale = np.sqrt(_max_frame_energy(s) / max(_max_frame_energy(n) * 10 ** (snr_db / 10), 1e-20))
    mixed = s + scale * n
    peak = float(np.max(np.abs(mixed)))
    out: npt.NDArray[np.float32] = (mixed / (2 * peak) if peak > 0 else mixed).astype(np.float32)
    return out


class _Tally:
    def __init__(self) -> None:
        self.n = 0
        self.right = 0
        self.accepted_right = 0
        self.accepted_wrong = 0
        self.confirmed = 0
        self.rejected = 0
        self.slots = 0
        self.slots_right = 0

    def add(self, rec: Recording, u: Understood) -> bool:
        got = dict(u.parse.slots) if u.parse else {}
        right = u.parse is not None and u.parse.intent == rec.intent and got == rec.slots
        self.n += 1
        self.right += right
        self.slots += len(rec.slots)
        self.slots_right += sum(got.get(k) == v for k, v in rec.slots.items())
        if u.decision == "accept":
            self.accepted_right += right
            self.accepted_wrong += not right
        elif u.decision == "confirm":
            self.confirmed += 1
        else:
            self.rejected += 1
        return right

    def summary(self) -> dict[str, Any]:
        n = max(self.n, 1)
        return {"recordings": self.n, "command_acceptance": round(self.right / n, 4),
                "slot_accuracy": round(self.slots_right / max(self.slots, 1), 4),
                "accepted_right": round(self.accepted_right / n, 4),
                "accepted_wrong": round(self.accepted_wrong / n, 4),
                "read_back": round(self.confirmed / n, 4),
                "refused": round(self.rejected / n, 4)}


def _reliability(points: Sequence[tuple[float, bool]], bins: int = 5) -> list[dict[str, Any]]:
    """Slot confidence against how often the slot was right, in equal-width bins."""
    out: list[dict[str, Any]] = []
    edges = np.linspace(0.0, 1.0, bins + 1)
    for lo, hi in itertools.pairwise(edges):
        inside = [ok for c, ok in points if lo <= c < hi or (hi == 1.0 and c == 1.0)]
        if inside:
            out.append({"confidence": f"{lo:.1f}-{hi:.1f}", "n": len(inside),
                        "right": round(sum(inside) / len(inside), 4)})
    return out


def run_real_bench(folder: str | Path, part: str = "all", limit: int | None = None,
                   snrs: Sequence[int] = SNRS_DB, noise_limit: int | None = None,
                   config: IntentConfig | None = None, seed: int = 0,
                   progress: Callable[[str], None] | None = None,
                   errors_kept: int = 20) -> dict[str, Any]:
    """Decode every recording clean and at each SNR; the ``real`` section of bench speech.

    limit: at most this many recordings (evenly spread); noise_limit: of those, at most this
    many at each SNR (the noisy decodes are most of the time)."""
    data = load_folder(folder)
    recs = [r for r in data.recordings if part == "all" or r.part == part]
    if not recs:
        raise RealVoicesError(f"no recordings in part {part!r} (parts: tune, heldout, all)")
    recs = _spread(recs, limit)
    decoder = IntentDecoder(data.grammar, config=config)
    rng = np.random.default_rng(seed)
    clean = _Tally()
    noisy: defaultdict[int, _Tally] = defaultdict(_Tally)
    by_part: defaultdict[tuple[str, str], _Tally] = defaultdict(_Tally)
    latencies: list[float] = []
    audio_s = 0.0
    reliability: list[tuple[float, bool]] = []
    errors: list[dict[str, Any]] = []
    noisy_recs = _spread(recs, noise_limit) if data.noise is not None else []
    conditions: list[tuple[int | None, Recording]] = [(None, r) for r in recs]
    conditions += [(snr, r) for snr in snrs for r in noisy_recs]
    for k, (snr, rec) in enumerate(conditions):
        speech = load_audio(rec.path)
        if snr is not None:
            assert data.noise is not None
            speech = mix_noise(speech, data.noise, snr, rng)
        u = decoder.decode(speech)
        latencies.append(u.latency_s)
        audio_s += len(speech) / 16000
        tally = clean if snr is None else noisy[snr]
        right = tally.add(rec, u)
        by_part[(rec.part, "clean" if snr is None else "noise")].add(rec, u)
        if snr is None and u.parse is not None:
            reliability.extend((c, u.parse.slots.get(s) == rec.slots.get(s))
                               for s, c in u.slot_confidence.items())
        if not right and len(errors) < errors_kept:
            errors.append({"file": rec.path.name, "snr_db": snr, "truth": rec.slots,
                           "heard": u.readings[0][0] if u.readings else "",
                           "understood": dict(u.parse.slots) if u.parse else None,
                           "decision": u.decision})
        if progress and (k + 1) % 25 == 0:
            progress(f"real voices: {k + 1}/{len(conditions)}")
    per_snr = {f"{s}dB": noisy[s].summary() for s in snrs if noisy[s].n}
    noise_mean = (round(float(np.mean([v["command_acceptance"] for v in per_snr.values()])), 4)
                  if per_snr else None)
    c = clean.summary()
    return {
        "folder": str(folder), "part": part, "recordings": len(recs),
        "noisy_recordings_per_snr": len(noisy_recs),
        "command_acceptance_clean": c["command_acceptance"],
        "command_acceptance_noise_mean": noise_mean,
        "slot_accuracy": c["slot_accuracy"],
        "accepted_wrong_clean": c["accepted_wrong"],
        "accepted_wrong_noise_mean": (round(float(np.mean(
            [v["accepted_wrong"] for v in per_snr.values()])), 4) if per_snr else None),
        "latency_ms_p95": round(1000 * float(np.percentile(latencies, 95)), 1),
        "latency_ms_median": round(1000 * float(np.median(latencies)), 1),
        "realtime_factor": round(sum(latencies) / max(audio_s, 1e-9), 4),
        "clean": c, "per_snr": per_snr,
        "per_part": {f"{p}_{kind}": t.summary() for (p, kind), t in sorted(by_part.items())},
        "reliability_clean": _reliability(reliability),
        "errors_sample": errors,
        "config": vars(decoder.config),
        "cpu_count": os.cpu_count(), "load_avg_1min": round(os.getloadavg()[0], 2),
        "goals": {"command_acceptance_clean": 0.95, "command_acceptance_noise_mean": 0.90},
    }


def _spread(items: list[Recording], limit: int | None) -> list[Recording]:
    if limit is None or limit >= len(items):
        return items
    idx = np.linspace(0, len(items) - 1, limit).round().astype(int)
    return [items[i] for i in sorted(set(idx.tolist()))]
