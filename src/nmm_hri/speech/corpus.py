"""A generated speech corpus of robot commands, with true word times.

Every item is a command of the paper's scenarios, spoken in fragments by Piper or espeak-ng
at a slow, normal or fast rate, with room noise mixed at 30, 20 or 10 dB SNR (or clean).
Word times come from the synthesiser (Piper's phoneme alignment, espeak-ng's word events)
and the known pauses between fragments. Everything is deterministic from the seed.

Splits: each *text* belongs to one split ("tune" or "heldout", about a third held out, by
a hash of the text), so no held-out sentence is ever heard while tuning, under any voice.

Files: ``<root>/<seed>/manifest.jsonl`` and one 16 kHz FLAC per item, under
``~/.cache/nmm-hri/speech-corpus`` by default (never in git).
"""

from __future__ import annotations

import hashlib
import json
import random
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from nmm_hri.speech.audio import SAMPLE_RATE_HZ, cache_dir, resample
from nmm_hri.speech.tts import synthesise

RATES = {"slow": 0.8, "normal": 1.0, "fast": 1.25}
SNRS_DB: tuple[float | None, ...] = (None, 30.0, 20.0, 10.0)
VOICES = ("piper", "espeak")
COLOURS = ("red", "green", "blue", "yellow", "white", "black", "orange", "purple", "pink",
           "brown", "grey")
PRONOUNS_OBJ = ("this", "that")
ANGLES = ("ninety degrees", "forty five degrees", "sixty degrees", "a hundred and twenty degrees",
          "thirty degrees", "one hundred degrees")

# (scenario, fragments). {c}: a colour or nothing; {p}: this/that; {q}: the other pronoun
TEMPLATES: tuple[tuple[str, str], ...] = (
    ("home", "go home | finish"),
    ("home", "home"),
    ("home", "reset | slowly"),
    ("home", "rest | quickly | done"),
    ("throw", "throw it | finish"),
    ("throw", "discard | this"),
    ("throw", "pick {p} rubbish | throw it"),
    ("throw", "grab {p} {c} trash | dispose of it | finish"),
    ("pick", "pick | {p} {c} cup"),
    ("pick", "grab {p} {c} mug | finish"),
    ("pick", "take | {p} {c} glass | slowly"),
    ("pick", "lift | {p} {c} bottle"),
    ("pick", "get {p} {c} box | quickly"),
    ("pick", "grasp {p} {c} cup | done"),
    ("push", "push | {p} plate | near | {q} bowl"),
    ("push", "slide {p} {c} plate | closer to me"),
    ("push", "nudge {p} {c} bowl | to the left"),
    ("push", "push {p} {c} box | to the right | ten centimetres"),
    ("push", "shove {p} plate | away | slowly"),
    ("push", "push {p} cup | next to | {q} plate"),
    ("put", "pick {p} {c} cup | put it | into {q} bowl"),
    ("put", "take {p} cup | place it | there"),
    ("put", "grab {p} {c} bottle | set it | on {q} plate | finish"),
    ("put", "pick {p} box | drop it | here"),
    ("put", "lift {p} {c} mug | move it | into {q} bin"),
    ("pour_cup", "pick {p} {c} cup | pour | into {q} cup"),
    ("pour_cup", "take {p} bottle | fill {q} {c} glass"),
    ("pour_cup", "grab {p} {c} cup | tip it | into {q} mug | slowly"),
    ("pour_bowl", "pick {p} {c} cup | pour it into {q} bowl | {angle} | finish"),
    ("pour_bowl", "pick | {p} cup | pour | {q} {c} bowl | {angle}"),
    ("pour_bowl", "grab {p} {c} bottle | pour into {q} bowl | {angle} | for two seconds"),
    ("rubbish", "pick {p} rubbish | throw it in the bin"),
    ("rubbish", "take {p} {c} paper | throw it | done"),
    ("water", "pick {p} {c} bottle | pour into {q} cup | then pass it to me"),
    ("water", "grab {p} jug | fill {q} {c} glass | give it to me | finish"),
    ("muesli", "pick {p} {c} box | pour into {q} bowl | then pick {p} milk | pour it | finish"),
    ("muesli", "take {p} muesli | pour | into {q} {c} dish | then get {p} bottle | pour | "
     "{angle}"),
    ("clean", "clean | the table | with {p} towel"),
    ("clean", "wipe | here | three times"),
    ("clean", "pick {p} {c} cloth | clean | there | finish"),
    ("clean", "scrub | {p} area | slowly"),
    ("flush", "pick {p} {c} cup | empty it | finish"),
    ("flush", "grab {p} bowl | flush it"),
    ("pass", "pick {p} {c} cup | bring it to me"),
    ("pass", "take {p} bottle | hand it over | quickly"),
    ("pass", "grab {p} {c} mug | serve it"),
    ("cancel", "pick {p} cup | cancel"),
    ("cancel", "pour into {p} bowl | stop"),
    ("plural", "pick these | {c} cups | put them there"),
    ("plural", "push those | plates | away"),
)


@dataclass(frozen=True)
class CorpusItem:
    id: str
    split: str  # tune | heldout
    scenario: str
    text: str  # fragments joined by " | "
    voice: str
    rate_name: str
    snr_db: float | None
    gaps_s: tuple[float, ...]
    audio: str  # file name inside the corpus folder
    words: tuple[tuple[str, float, float], ...]  # true (word, t_start, t_end), seconds

    @property
    def reference(self) -> str:
        return " ".join(w for w, _, _ in self.words)


def split_of(text: str, heldout_fraction: float = 1 / 3) -> str:
    h = int(hashlib.sha1(text.encode()).hexdigest()[:8], 16) / 0xFFFFFFFF
    return "heldout" if h < heldout_fraction else "tune"


def _fill(template: str, rng: random.Random) -> str:
    p = rng.choice(PRONOUNS_OBJ)
    q = "that" if p == "this" else "this"
    colour = rng.choice(COLOURS) if rng.random() < 0.55 else ""
    text = template.format(p=p, q=q, c=colour, angle=rng.choice(ANGLES))
    return " ".join(text.split()).replace(" |", " |").strip()


def room_noise(n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
    """Room-like noise: pink-ish broadband hiss + a ventilation hum + slow level drift."""
    white = rng.standard_normal(n)
    spec = np.fft.rfft(white)
    freqs = np.fft.rfftfreq(n, 1 / SAMPLE_RATE_HZ)
    spec /= np.sqrt(np.maximum(freqs, 20.0))  # 1/f power
    spec[freqs > 6000] *= 0.3
    pink = np.fft.irfft(spec, n)
    t = np.arange(n) / SAMPLE_RATE_HZ
    hum = sum(0.3 / k * np.sin(2 * np.pi * 50 * k * t + rng.uniform(0, 6.3)) for k in (1, 2, 3))
    drift = 1.0 + 0.3 * np.sin(2 * np.pi * t / rng.uniform(2.0, 5.0))
    noise = pink / (np.std(pink) + 1e-9) * drift + hum
    out: npt.NDArray[np.float32] = (noise / (np.std(noise) + 1e-9)).astype(np.float32)
    return out


def mix_at_snr(speech: npt.NDArray[np.float32], snr_db: float, rng: np.random.Generator
               ) -> npt.NDArray[np.float32]:
    """Add room noise so that speech power (over its active part) / noise power = snr_db."""
    active = np.abs(speech) > 0.01 * np.max(np.abs(speech))
    p_speech = float(np.mean(speech[active] ** 2)) if active.any() else 1e-6
    noise = room_noise(len(speech), rng)
    gain = np.sqrt(p_speech / (10 ** (snr_db / 10)))
    mixed = speech + gain * noise
    peak = float(np.max(np.abs(mixed)))
    out: npt.NDArray[np.float32] = (mixed / peak * 0.9 if peak > 0.99 else mixed).astype(
        np.float32)
    return out


def plan(n_texts: int = 100, seed: int = 0) -> list[dict[str, object]]:
    """The items to generate (no audio yet): each text under voice x rate x SNR draws."""
    rng = random.Random(seed)
    texts: list[tuple[str, str]] = []
    seen: set[str] = set()
    # every template once (coverage), then random fills
    order = list(TEMPLATES) + [rng.choice(TEMPLATES) for _ in range(n_texts * 3)]
    for scenario, template in order:
        text = _fill(template, rng)
        if text not in seen:
            seen.add(text)
            texts.append((scenario, text))
        if len(texts) >= n_texts:
            break
    # make sure every colour appears in some text
    for colour in COLOURS:
        if not any(colour in t for _, t in texts):
            texts.append(("pick", f"pick | that {colour} cup"))
    items: list[dict[str, object]] = []
    for k, (scenario, text) in enumerate(texts):
        n_frag = text.count("|") + 1
        for voice in VOICES:
            rate_name = rng.choice(list(RATES))
            gaps = tuple(round(rng.uniform(0.25, 0.7), 3) for _ in range(n_frag - 1))
            for snr in rng.sample(list(SNRS_DB), 2):
                items.append(dict(
                    id=f"{k:03d}-{voice}-{rate_name}-{'clean' if snr is None else int(snr)}",
                    split=split_of(text), scenario=scenario, text=text, voice=voice,
                    rate_name=rate_name, snr_db=snr, gaps_s=gaps,
                ))
    return items


def corpus_dir(seed: int = 0, root: Path | None = None) -> Path:
    return (root or cache_dir("speech-corpus")) / f"seed{seed}"


def generate(n_texts: int = 100, seed: int = 0, root: Path | None = None,
             verbose: bool = False) -> Path:
    """Synthesise and write the corpus (skips items already on disk). Returns its folder."""
    import soundfile as sf

    out = corpus_dir(seed, root)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / "manifest.jsonl"
    lines: list[str] = []
    for spec in plan(n_texts, seed):
        audio_name = f"{spec['id']}.flac"
        res = synthesise(str(spec["text"]), voice=str(spec["voice"]),
                         rate=RATES[str(spec["rate_name"])],
                         gaps_s=tuple(spec["gaps_s"]),  # type: ignore[arg-type]
                         lead_s=0.4, tail_s=0.6)
        samples = resample(res.samples, res.sample_rate_hz)
        snr = spec["snr_db"]
        if snr is not None:
            nrng = np.random.default_rng(
                int(hashlib.sha1(str(spec["id"]).encode()).hexdigest()[:8], 16) + seed)
            samples = mix_at_snr(samples, float(snr), nrng)  # type: ignore[arg-type]
        path = out / audio_name
        if not path.exists():
            sf.write(str(path), samples, SAMPLE_RATE_HZ, format="FLAC")
        item = CorpusItem(
            id=str(spec["id"]), split=str(spec["split"]), scenario=str(spec["scenario"]),
            text=str(spec["text"]), voice=str(spec["voice"]), rate_name=str(spec["rate_name"]),
            snr_db=None if snr is None else float(snr),  # type: ignore[arg-type]
            gaps_s=tuple(spec["gaps_s"]),  # type: ignore[arg-type]
            audio=audio_name,
            words=tuple((w.text.lower(), round(w.t_start, 4), round(w.t_end, 4))
                        for w in res.words),
        )
        lines.append(json.dumps(asdict(item)))
        if verbose and len(lines) % 50 == 0:
            print(f"{len(lines)} items", flush=True)
    manifest.write_text("\n".join(lines) + "\n")
    return out


def load(seed: int = 0, root: Path | None = None, split: str | None = None
         ) -> Iterator[tuple[CorpusItem, Path]]:
    """Items of a generated corpus (and each item's audio path)."""
    folder = corpus_dir(seed, root)
    manifest = folder / "manifest.jsonl"
    if not manifest.exists():
        raise FileNotFoundError(
            f"no speech corpus at {folder}: run python tools/speech_corpus/generate.py "
            f"--seed {seed}")
    for line in manifest.read_text().splitlines():
        if not line.strip():
            continue
        raw = json.loads(line)
        raw["gaps_s"] = tuple(raw["gaps_s"])
        raw["words"] = tuple(tuple(w) for w in raw["words"])
        item = CorpusItem(**raw)
        if split is None or item.split == split:
            yield item, folder / item.audio
