"""Simulated participants: seeded variation in pointing, speech and position.

The numbers are stated models, not measurements of people:
- pointing: a systematic per-person offset (|N(0, 2.5 deg)|, Mayer et al. CHI 2015 found
  large systematic displacements) plus per-frame noise (1.5-4 deg RMS), a dwell of
  0.8-1.6 s, and an onset 0-0.5 s before the pronoun;
- speech: slow / normal / fast rates (0.45 / 0.32 / 0.25 s per word), pauses of 0.2-0.6 s
  between fragments, a filler word ("um", "uh") in 15% of fragments;
- position: 1.5-2.5 m from the camera, 0.4 m either side of the table's axis;
- with visual feedback the participant watches the highlighted object and corrects the
  ray until the right one is highlighted (the systematic offset goes, at 0.7 s a correction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WORD_S = {"slow": 0.45, "normal": 0.32, "fast": 0.25}
CORRECTION_S = 0.7


@dataclass(frozen=True)
class Participant:
    seed: int
    distance_m: float
    lateral_m: float
    offset_deg: float
    noise_deg: float
    dwell_s: float
    onset_lead_s: float
    rate: str
    pause_s: float
    filler_prob: float
    feedback: bool

    @property
    def word_s(self) -> float:
        return WORD_S[self.rate]


def sample_participant(seed: int, feedback: bool = True) -> Participant:
    rng = np.random.default_rng(10_000 + seed)
    return Participant(
        seed=seed,
        distance_m=float(rng.uniform(1.5, 2.5)),
        lateral_m=float(rng.uniform(-0.4, 0.4)),
        offset_deg=float(abs(rng.normal(0.0, 2.5))),
        noise_deg=float(rng.uniform(1.5, 4.0)),
        dwell_s=float(rng.uniform(0.8, 1.6)),
        onset_lead_s=float(rng.uniform(0.0, 0.5)),
        rate=str(rng.choice(["slow", "normal", "fast"], p=[0.4, 0.45, 0.15])),
        pause_s=float(rng.uniform(0.2, 0.6)),
        filler_prob=0.15,
        feedback=feedback,
    )


def offset_xy_rad(p: Participant, rng: np.random.Generator) -> tuple[float, float]:
    phase = rng.uniform(0.0, 2.0 * math.pi)
    r = math.radians(p.offset_deg)
    return r * math.cos(phase), r * math.sin(phase)
