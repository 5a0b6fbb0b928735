"""Errors perception raises on purpose (bad input yields a status, not one of these)."""

from __future__ import annotations

from nmm_hri.errors import NmmHriError


class PerceptionError(NmmHriError):
    """A perception component was misconfigured (a missing model file, a bad option)."""
