"""Perception from RGB-D: objects on the table, the human skeleton and the pointing ray.

The same code runs on simulated frames and on a real RealSense. Bad input (no depth, no
table, no person, two people) gives a status, never an exception.
"""

from nmm_hri.perception.classify import PROTOTYPES, Prototype, classify
from nmm_hri.perception.errors import PerceptionError
from nmm_hri.perception.objects import (
    ObjectMeasurement,
    TableStatus,
    TabletopConfig,
    TabletopResult,
    TabletopSegmenter,
)

__all__ = [
    "PROTOTYPES",
    "ObjectMeasurement",
    "PerceptionError",
    "Prototype",
    "TableStatus",
    "TabletopConfig",
    "TabletopResult",
    "TabletopSegmenter",
    "classify",
]
