"""Low-light enhancement: noise estimate, gain, temporal averaging with a motion reset, and
the real pose model on rendered dark frames."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from nmm_hri.perception.enhance import LowLightEnhancer, estimate_noise


def _scene(h: int = 120, w: int = 160) -> np.ndarray:
    """A smooth gradient with a bright bar: structure the noise estimate must ignore."""
    img = np.zeros((h, w, 3), np.float64)
    img[...] = np.linspace(40, 200, w)[None, :, None]
    img[40:80, 60:70] = 250
    return img


def test_noise_estimate_recovers_a_known_sigma() -> None:
    rng = np.random.default_rng(0)
    gray = _scene()[..., 0]
    for sigma in (2.0, 8.0, 20.0):
        noisy = gray + rng.normal(0.0, sigma, gray.shape)
        assert estimate_noise(noisy) == pytest.approx(sigma, rel=0.15, abs=0.8)
    assert estimate_noise(gray) < 1.5


def test_bright_frames_pass_unchanged() -> None:
    img = np.clip(_scene(), 0, 255).astype(np.uint8)
    out, info = LowLightEnhancer()(img)
    assert out is img and not info.applied and info.frames_averaged == 1


def test_dark_frames_are_brightened_averaged_and_reset_on_motion() -> None:
    rng = np.random.default_rng(1)
    enh = LowLightEnhancer()

    def dark(shift: int = 0) -> np.ndarray:
        img = np.roll(_scene(), shift, axis=1) * 0.08 + rng.normal(0.0, 2.0, (120, 160, 3))
        return np.clip(img, 0, 255).astype(np.uint8)

    first = dark()
    out, info = enh(first)
    assert info.applied and info.gain > 5.0
    assert out.mean() > 4.0 * first.mean()
    for k in range(2, 10):
        out, info = enh(dark())
        assert info.frames_averaged == min(k, enh.config.max_frames)
    noise_avg = info.noise_grey
    # the bright bar moves 20 px: the average starts again instead of smearing it
    out, info = enh(dark(shift=20))
    assert info.frames_averaged == 1
    assert info.noise_grey > 1.5 * noise_avg  # one frame is noisier than eight
    with pytest.raises(ValueError):
        enh(np.zeros((4, 4), np.uint8))


@pytest.mark.parametrize("lux", [5.0, 1.0])
def test_pose_model_finds_the_person_in_dark_rendered_frames(lux: float) -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("mediapipe")
    from nmm_hri.perception.lowlight import simulate_low_light
    from nmm_hri.perception.pose import MediaPipePose
    from nmm_hri.sim.world import SimWorld

    rng = np.random.default_rng(0)
    with SimWorld("six_cups", 0) as w:
        target = w.scene_state().objects[1]
        w.human.point_at(target.position, w.time, 1.5)
        w.advance(0.9)
        clean = w.render_rgbd()
        frames = [simulate_low_light(clean, lux, rng).colour for _ in range(8)]
    pose = MediaPipePose(video=False)
    enh = LowLightEnhancer()

    def arm_found(rgb: np.ndarray) -> bool:
        """The pointing arm's elbow and wrist within 15 px of those in the lit frame (the
        model's left/right labels may swap; the lifter decides sides in 3D)."""
        kp = pose.detect(rgb)
        if kp is None:
            return False
        err = min(max(float(np.hypot(*np.subtract(kp.uv[side + j], ref.uv["right_" + j])))
                      for j in ("elbow", "wrist")) for side in ("right_", "left_"))
        return err < 15.0

    try:
        ref = pose.detect(np.asarray(clean.colour))
        assert ref is not None
        assert not any(arm_found(f) for f in frames[:3])  # as dark as the camera gives it
        found = [arm_found(enh(f)[0]) for f in frames]
    finally:
        pose.close()
    # 5 lux: nearly every frame; 1 lux: once a few frames have been averaged
    if lux >= 5:
        assert sum(found) >= 6, found
    else:
        assert sum(found[5:]) >= 2 and not found[0], found
