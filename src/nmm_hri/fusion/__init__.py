"""Fusion: words + pointing rays -> the command sequence C = {C1, ..., omega}."""

from nmm_hri.fusion.deictic import point_to_ray_distance, resolve_deictic
from nmm_hri.fusion.fuser import CommandFuser, FusionConfig, fuse

__all__ = ["CommandFuser", "FusionConfig", "fuse", "point_to_ray_distance", "resolve_deictic"]
