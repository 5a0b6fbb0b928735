"""Low-light enhancement of the colour frame before the pose model.

In dim light (below about 50 lux) a colour sensor at its exposure limit gives a dark,
grainy image on which MediaPipe finds no person. Everything here is computed from the
frames themselves, so it works the same on a RealSense and on simulated frames:

1. Temporal averaging: while the scene holds still (a person holding a pointing pose),
   the last ``max_frames`` dark frames are averaged, which divides the sensor noise by
   the square root of their number. A change bigger than the noise (the person moves)
   starts the average again, so a moving arm is never smeared.
2. Gain: the average is scaled so its ``white_percentile`` brightness becomes
   ``target_white`` (the camera's auto-exposure, finished in software).
3. Denoise: a Gaussian blur whose width follows the noise left after averaging and
   gain, estimated from the image itself (Immerkaer's Laplacian estimator).

Frames that need less gain than ``dark_gain`` pass unchanged and reset the average, so
well-lit frames cost nothing and lag nothing.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]
F32 = npt.NDArray[np.float32]

_LAPLACE_NOISE = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)


@dataclass(frozen=True)
class EnhancerConfig:
    dark_gain: float = 1.6  # a frame needing less gain than this is left alone
    white_percentile: float = 99.5
    target_white: float = 235.0
    max_gain: float = 40.0
    max_frames: int = 8  # averaged while the scene holds still
    target_noise: float = 3.0  # grey levels of noise the blur aims to leave
    min_sigma_px: float = 1.0  # the blur of any enhanced frame ...
    max_sigma_px: float = 3.0  # ... and at most this (a wider one erases the forearm)
    motion_scale: int = 4  # motion is judged on images this many times smaller ...
    motion_sigma_px: float = 1.0  # ... blurred by this (pixels of the small image)
    motion_noise_k: float = 5.0  # a change this many noise sigmas is motion ...
    motion_min_grey: float = 10.0  # ... and at least this many grey levels ...
    motion_fraction: float = 0.0005  # ... over this fraction of the image


@dataclass(frozen=True)
class Enhancement:
    """What the enhancer did to one frame (for the UI and the benchmark)."""

    gain: float  # 1.0: the frame was bright enough and passed unchanged
    frames_averaged: int
    noise_grey: float  # estimated noise after gain, before the blur (grey levels)
    sigma_px: float  # Gaussian blur applied (0: none)

    @property
    def applied(self) -> bool:
        return self.gain > 1.0


def estimate_noise(gray: npt.ArrayLike) -> float:
    """Standard deviation of additive white noise in a grey image (Immerkaer 1996): the
    mean absolute response to a Laplacian difference kernel, which cancels smooth image
    content."""
    g = np.asarray(gray, dtype=np.float32)
    if g.ndim != 2 or min(g.shape) < 3:
        return 0.0
    r = cv2.filter2D(g, -1, _LAPLACE_NOISE)[1:-1, 1:-1]
    return float(math.sqrt(math.pi / 2.0) * np.mean(np.abs(r)) / 6.0)


def _luma(rgb: npt.NDArray[np.integer[Any] | np.floating[Any]]) -> F32:
    return np.asarray(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY),
                      dtype=np.float32)


class LowLightEnhancer:
    """enhancer(rgb) -> (rgb for the pose model, Enhancement). Keeps a short frame history;
    call reset() when the camera or the scene changes on purpose."""

    def __init__(self, config: EnhancerConfig | None = None) -> None:
        self.config = config or EnhancerConfig()
        self._frames: deque[F32] = deque(maxlen=max(1, self.config.max_frames))
        self._sum: F32 | None = None

    def reset(self) -> None:
        self._frames.clear()
        self._sum = None

    def gain_for(self, rgb: npt.NDArray[np.integer[Any] | np.floating[Any]]) -> float:
        """The gain that brings the image's white point to the target (1 for bright);
        a 4x subsampled image gives the same answer for a fraction of the cost."""
        cfg = self.config
        white = float(np.percentile(_luma(rgb), cfg.white_percentile))
        return float(np.clip(cfg.target_white / max(white, 1e-3), 1.0, cfg.max_gain))

    def __call__(self, rgb: U8) -> tuple[U8, Enhancement]:
        cfg = self.config
        img = np.asarray(rgb)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {img.dtype} "
                             f"{img.shape}")
        gain = self.gain_for(img[::4, ::4])
        if gain < cfg.dark_gain:
            self.reset()
            return img, Enhancement(1.0, 1, 0.0, 0.0)
        f = img.astype(np.float32)
        if self._frames and (self._frames[0].shape != f.shape or self._moved(f, gain)):
            self.reset()
        if self._sum is None:
            self._sum = f.copy()
        else:
            if len(self._frames) == self._frames.maxlen:
                self._sum -= self._frames[0]
            self._sum += f
        self._frames.append(f)
        n = len(self._frames)
        mean = self._sum / np.float32(n)
        gain = self.gain_for(mean[::4, ::4])
        out = cv2.convertScaleAbs(mean, alpha=gain)  # saturates to uint8
        noise = estimate_noise(_luma(out[::2, ::2]))
        sigma = float(np.clip(noise / (cfg.target_noise * 2.0 * math.sqrt(math.pi)),
                              cfg.min_sigma_px, cfg.max_sigma_px))
        k = 2 * int(math.ceil(3.0 * sigma)) + 1
        enhanced = np.asarray(cv2.GaussianBlur(out, (k, k), sigma), dtype=np.uint8)
        return enhanced, Enhancement(gain, n, noise, sigma)

    def _moved(self, f: F32, gain: float) -> bool:
        """Whether the new frame differs from the running average by more than noise."""
        cfg = self.config
        assert self._sum is not None
        mean = self._sum / np.float32(len(self._frames))
        s = max(1, cfg.motion_scale)
        h, w = f.shape[:2]
        size = (max(1, w // s), max(1, h // s))

        def small(x: F32) -> F32:
            y = cv2.resize(_luma(x) * np.float32(gain), size, interpolation=cv2.INTER_AREA)
            return np.asarray(cv2.GaussianBlur(y, (0, 0), cfg.motion_sigma_px), np.float32)

        a, b = small(f), small(mean)
        # white noise after area averaging (1/s) and the blur (1 / (2 sqrt(pi) sigma))
        noise = estimate_noise(_luma(f[::2, ::2]) * np.float32(gain)) / s / (
            2.0 * math.sqrt(math.pi) * cfg.motion_sigma_px)
        thr = max(cfg.motion_min_grey, cfg.motion_noise_k * noise * math.sqrt(2.0))
        return bool(np.mean(np.abs(a - b) > thr) > cfg.motion_fraction)
