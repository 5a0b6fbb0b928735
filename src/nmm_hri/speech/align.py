"""Word times by forced alignment: pocketsphinx aligns a known transcript to the audio.

Whisper's own word times come from cross-attention and are often 100-300 ms off (the first
word of a clip tends to start at 0). The pronoun's time picks the pointed object, so the
Whisper backends re-time their words here: pocketsphinx (10 ms frames, the en-us acoustic
model and CMU dictionary in its wheel) aligns the recognised words to the segment audio.
Words the dictionary lacks keep the recogniser's times.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from functools import cache
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.speech.audio import SAMPLE_RATE_HZ
from nmm_hri.vocabulary import split_tokens

_ONES = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
         "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen",
         "eighteen", "nineteen"]
_TENS = ["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"]


def number_to_words(n: int) -> list[str]:
    """0..9999 as spoken words (for aligning digits Whisper wrote)."""
    if n < 20:
        return [_ONES[n]]
    if n < 100:
        return [_TENS[n // 10]] + ([_ONES[n % 10]] if n % 10 else [])
    if n < 1000:
        rest = number_to_words(n % 100) if n % 100 else []
        return [_ONES[n // 100], "hundred", *rest]
    rest = number_to_words(n % 1000) if n % 1000 else []
    return [*number_to_words(n // 1000), "thousand", *rest]


def spoken_tokens(text: str) -> list[str]:
    out: list[str] = []
    for tok in split_tokens(text):
        if tok.isdigit() and len(tok) <= 4:
            out.extend(number_to_words(int(tok)))
        elif tok == "°":
            out.append("degrees")
        elif tok:
            out.append(tok)
    return out


class ForcedAligner:
    def __init__(self) -> None:
        import pocketsphinx

        self._decoder: Any = pocketsphinx.Decoder(samprate=SAMPLE_RATE_HZ, logfn=os.devnull)
        self._lock = threading.Lock()

    def known(self, token: str) -> bool:
        return self._decoder.lookup_word(token) is not None

    def align(self, samples: npt.NDArray[np.float32], tokens: Sequence[str]
              ) -> list[tuple[float, float]] | None:
        """(start, end) seconds per token, or None when alignment fails. OOV tokens: NaN."""
        usable = [t for t in tokens if self.known(t)]
        if not usable or len(samples) < SAMPLE_RATE_HZ * 0.1:
            return None
        pcm = (np.clip(samples, -1.0, 1.0) * 32767).astype(np.int16).tobytes()
        with self._lock:
            try:
                self._decoder.set_align_text(" ".join(usable))
                self._decoder.start_utt()
                self._decoder.process_raw(pcm, full_utt=True)
                self._decoder.end_utt()
                frame_s = 1.0 / float(self._decoder.config["frate"])
                segs = [(s.word.split("(")[0], s.start_frame * frame_s,
                         (s.end_frame + 1) * frame_s) for s in (self._decoder.seg() or [])]
            except (RuntimeError, ValueError, TypeError):
                return None
        segs = [s for s in segs if not s[0].startswith("<") and not s[0].startswith("[")]
        if [s[0] for s in segs] != usable:
            return None
        it = iter(segs)
        return [(next(it)[1:]) if self.known(t) else (float("nan"), float("nan"))
                for t in tokens]


@cache
def get_aligner() -> ForcedAligner | None:
    try:
        return ForcedAligner()
    except ImportError:
        return None
