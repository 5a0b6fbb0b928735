"""Render-to-lux: turn a well-lit frame into one taken at an illuminance of 1-600 lux.

A model of a RealSense D435i colour sensor under auto-exposure that has reached its
limit: the signal scales with illuminance below ``full_exposure_lux`` (about an office's
300-500 lux lets the sensor run at its reference exposure), photon shot noise grows as the
signal shrinks (Poisson with ``full_well_e`` electrons at full signal), read noise is
constant, and the result is quantised to 8 bits. The active IR projector lights the
depth stream itself, so depth degrades far less: a few more holes and a little more noise
as ambient light falls (from ``depth_hole_fraction_at_1lux``), nothing more.
Every random choice uses the rng passed in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmm_hri.messages import RGBDFrame

LUX_LEVELS = (1, 5, 10, 50, 100, 300, 600)


@dataclass(frozen=True)
class LowLightModel:
    full_exposure_lux: float = 400.0  # at or above this, the image is the rendered one
    full_well_e: float = 4000.0  # electrons at full signal (shot noise)
    read_noise_e: float = 6.0  # electrons RMS
    gain_boost_max: float = 8.0  # the camera's analogue gain raises dim images this much
    depth_hole_fraction_at_1lux: float = 0.02
    depth_noise_m_at_1lux: float = 0.002


def simulate_low_light(frame: RGBDFrame, lux: float, rng: np.random.Generator,
                       model: LowLightModel | None = None) -> RGBDFrame:
    """The frame as the camera would see it at `lux` (1-600): darker and noisier colour,
    slightly degraded depth. lux >= full_exposure_lux adds only the sensor's own noise."""
    m = model or LowLightModel()
    if lux <= 0:
        raise ValueError(f"lux must be positive, got {lux}")
    rel = min(1.0, float(lux) / m.full_exposure_lux)  # light reaching the sensor
    boost = min(m.gain_boost_max, 1.0 / rel)  # analogue gain (amplifies noise too)
    signal = np.asarray(frame.colour, dtype=np.float64) / 255.0 * rel  # linear-ish
    electrons = rng.poisson(signal * m.full_well_e).astype(np.float64)
    electrons += rng.normal(0.0, m.read_noise_e, electrons.shape)
    out = electrons / m.full_well_e * boost
    colour = np.clip(out * 255.0, 0, 255).round().astype(np.uint8)
    depth = np.array(frame.depth_m, dtype=np.float32, copy=True)
    dark = 1.0 - min(1.0, np.log10(max(lux, 1.0)) / np.log10(m.full_exposure_lux))
    if dark > 0:
        holes = rng.random(depth.shape) < m.depth_hole_fraction_at_1lux * dark
        noise = rng.normal(0.0, m.depth_noise_m_at_1lux * dark, depth.shape)
        depth = np.where(depth > 0, depth + noise.astype(np.float32), 0.0).astype(np.float32)
        depth[holes] = 0.0
    return RGBDFrame(colour, depth, frame.intrinsics, frame.T_base_camera, frame.t)
