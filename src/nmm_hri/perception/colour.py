"""Colour names from pixels: HSV rules after an exposure correction against the table.

The names are the vocabulary's colours (red, green, blue, yellow, white, black, orange,
purple, pink, brown, grey). Thresholds were read off rendered frames of the simulated
scene (key + head light) and fit a RealSense colour stream in an ordinary room; the
exposure correction scales the image so the table's median brightness is
``reference_table_value``, which keeps names stable from dim to bright light.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]


def rgb_to_hsv(pixels: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 3) RGB in 0..255 -> (N, 3) HSV with H in degrees [0, 360), S and V in [0, 1]."""
    p = np.asarray(pixels, dtype=np.float64).reshape(-1, 3) / 255.0
    r, g, b = p[:, 0], p[:, 1], p[:, 2]
    mx = p.max(axis=1)
    mn = p.min(axis=1)
    delta = mx - mn
    h = np.zeros_like(mx)
    nz = delta > 1e-9
    rm = nz & (mx == r)
    gm = nz & (mx == g) & ~rm
    bm = nz & ~rm & ~gm
    h[rm] = (60.0 * ((g[rm] - b[rm]) / delta[rm])) % 360.0
    h[gm] = 60.0 * ((b[gm] - r[gm]) / delta[gm]) + 120.0
    h[bm] = 60.0 * ((r[bm] - g[bm]) / delta[bm]) + 240.0
    s = np.where(mx > 1e-9, delta / np.maximum(mx, 1e-9), 0.0)
    return np.stack([h, s, mx], axis=1)


def circular_median_deg(h: npt.NDArray[np.float64]) -> float:
    """A robust centre of hue angles (degrees): the median after unwrapping at the mean."""
    if h.size == 0:
        return 0.0
    rad = np.radians(h)
    mean = float(np.degrees(np.arctan2(np.sin(rad).mean(), np.cos(rad).mean())))
    unwrapped = (h - mean + 180.0) % 360.0 - 180.0
    return float((np.median(unwrapped) + mean) % 360.0)


def exposure_gain(table_pixels: npt.ArrayLike, reference_table_value: float = 0.9,
                  max_gain: float = 40.0) -> float:
    """Gain that brings the table's median brightness (V) to the reference."""
    px = np.asarray(table_pixels, dtype=np.float64).reshape(-1, 3)
    if len(px) == 0:
        return 1.0
    v = float(np.median(px.max(axis=1))) / 255.0
    if v <= 1e-3:
        return max_gain
    return float(np.clip(reference_table_value / v, 0.25, max_gain))


def name_colour(pixels: npt.ArrayLike, gain: float = 1.0) -> str:
    """The colour name of an object's pixels ((N, 3) uint8 RGB), after an exposure gain."""
    px = np.clip(np.asarray(pixels, dtype=np.float64).reshape(-1, 3) * gain, 0.0, 255.0)
    if len(px) == 0:
        return ""
    hsv = rgb_to_hsv(px)
    v90 = float(np.percentile(hsv[:, 2], 90))
    chromatic = hsv[hsv[:, 1] > 0.3]
    if len(chromatic) < 0.3 * len(hsv):
        s_med = float(np.median(hsv[:, 1]))
        if v90 > 0.72:
            return "white" if s_med < 0.2 else "grey"
        if v90 < 0.3:
            return "black"
        return "grey"
    h = circular_median_deg(chromatic[:, 0])
    s = float(np.median(chromatic[:, 1]))
    v = float(np.percentile(chromatic[:, 2], 90))
    if v < 0.22:
        return "black"
    if h >= 345.0 or h < 12.0:
        if s < 0.6 and v > 0.7:
            return "pink"
        return "brown" if v < 0.5 else "red"
    if h < 42.0:
        if s < 0.8 or v < 0.7:
            return "brown"
        return "orange"
    if h < 70.0:
        return "yellow" if v > 0.5 else "brown"
    if h < 170.0:
        return "green"
    if h < 255.0:
        return "blue"
    if h < 295.0:
        return "purple"
    return "pink"
