"""NMM-HRI: speech and pointing fused into verified robot programs."""

__version__ = "0.1.0"
