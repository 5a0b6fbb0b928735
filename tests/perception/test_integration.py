"""Robot self-filter, recorded frames in session files, and perception wired to fusion."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from nmm_hri.messages import CameraIntrinsics, RGBDFrame
from nmm_hri.perception.errors import PerceptionError
from nmm_hri.perception.recording import decode_frame, encode_frame
from nmm_hri.perception.self_filter import RobotCapsules, link_frames
from nmm_hri.robot.kinematics import Q_HOME, fk_flange


def _frame(t: float = 1.5) -> RGBDFrame:
    rng = np.random.default_rng(0)
    vv, uu = np.mgrid[0:48, 0:64]
    colour = np.stack([uu * 4, vv * 5, 255 - uu * 2], axis=2).astype(np.uint8)
    depth = rng.uniform(0.3, 3.0, (48, 64)).astype(np.float32)
    depth[5, 7] = 0.0
    T = np.eye(4)
    T[:3, 3] = (0.1, -1.2, 0.9)
    return RGBDFrame(colour, depth, CameraIntrinsics(64, 48, 60.0, 61.0, 31.5, 23.5), T, t)


def test_link_frames_end_at_the_flange() -> None:
    frames = link_frames(Q_HOME)
    assert np.allclose(frames[6], fk_flange(Q_HOME))


def test_capsules_mark_the_arm_and_not_the_table() -> None:
    caps = RobotCapsules.from_joints(Q_HOME)
    flange = fk_flange(Q_HOME)[:3, 3]
    pts = np.array([flange, [0.0, 0.0, 0.1], [0.45, -0.3, 0.04], [0.3, 0.3, 0.05]])
    assert caps(pts).tolist() == [True, True, False, False]
    assert caps(np.zeros((0, 3))).shape == (0,)


def test_frame_codec_round_trip() -> None:
    f = _frame()
    rec = encode_frame(f, robot_q=Q_HOME, jpeg_quality=95)
    back = decode_frame(rec)
    assert back.robot_q == pytest.approx(Q_HOME)
    g = back.frame
    assert g.t == f.t and g.intrinsics == f.intrinsics
    assert np.allclose(g.T_base_camera, f.T_base_camera)
    assert np.max(np.abs(g.depth_m - f.depth_m)) <= 0.0005 + 1e-6  # millimetres, lossless
    assert g.depth_m[5, 7] == 0.0
    assert np.mean(np.abs(g.colour.astype(float) - f.colour)) < 3


def test_frame_codec_errors_name_the_field() -> None:
    rec = encode_frame(_frame())
    with pytest.raises(PerceptionError, match="colour_jpeg"):
        decode_frame({**rec, "colour_jpeg": "not base64!"})
    with pytest.raises(PerceptionError, match="intrinsics say"):
        decode_frame({**rec, "intrinsics": {**rec["intrinsics"], "width": 65}})


def test_session_holds_frames() -> None:
    from nmm_hri.errors import SessionFormatError
    from nmm_hri.session import parse_session

    rec = encode_frame(_frame(), robot_q=Q_HOME)
    base = {"format": "nmm-hri-session", "version": 1, "scene": [], "words": []}
    s = parse_session({**base, "frames": [rec]})
    assert len(s.frames) == 1 and s.frames[0].frame.depth_m.shape == (48, 64)
    with pytest.raises(SessionFormatError, match="robot_q"):
        parse_session({**base, "frames": [{**rec, "robot_q": [0.0]}]})
    bad = parse_session({**base, "frames": [{**rec, "depth_png_mm": rec["colour_jpeg"]}]})
    with pytest.raises(SessionFormatError, match=r"frames\[0\]"):
        _ = bad.frames


@pytest.mark.skipif(pytest.importorskip("mujoco") is None, reason="mujoco")
def test_self_filter_finds_objects_beside_the_arm() -> None:
    """On the default scene the bowl and plate touch the arm in the image: with the
    joint angles (as on a real arm) or the simulator's mask they are found."""
    from nmm_hri.bench.perception import object_visibility
    from nmm_hri.perception.integration import perceive_scene
    from nmm_hri.perception.pipeline import Perception, PerceptionConfig
    from nmm_hri.perception.self_filter import robot_mask_from_segmentation
    from nmm_hri.sim.world import SimWorld

    with SimWorld("default", 0) as w:
        vis = object_visibility(w)
        everything = w.scene_state().objects
        truth = [o for o in everything if vis[o.id] >= 0.5]
        assert {"bowl_green", "plate"} <= {o.id for o in truth}
        scene = perceive_scene(w, n_frames=2)
        frame = w.render_rgbd(noise=True)
        masked = Perception(PerceptionConfig(people=False)).detect_objects(
            frame, robot_mask=robot_mask_from_segmentation(w))[1]
    for found in (scene.objects, masked):
        for t in truth:
            if t.width_m < 0.03:
                continue
            d = min(np.hypot(o.position[0] - t.position[0], o.position[1] - t.position[1])
                    for o in found)
            # the open bin's far wall is under the gripper at home: found, centre 5 cm off
            assert d < (0.06 if t.id == "bin" else 0.03), (t.id, d)
        # nothing of the arm itself is reported as an object
        assert len(found) <= len(everything)


def test_recorded_session_replays_through_perception() -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("mediapipe")
    from nmm_hri.fusion.deictic import resolve_deictic
    from nmm_hri.perception.integration import perceive_recording
    from nmm_hri.session import parse_session
    from nmm_hri.sim.world import SimWorld

    with SimWorld("six_cups", 0) as w:
        cups = w.scene_state().objects
        target = next(c for c in cups if c.id == "cup_yellow")
        w.human.point_at(target.position, w.time + 0.05, 1.2, offset_m=(0, 0, 0), noise_m=0.0)
        w.advance(0.9)
        recs = []
        for _ in range(3):
            recs.append(encode_frame(w.render_rgbd(noise=True), robot_q=w.data.qpos[:6]))
            w.advance(1 / 15)
    s = parse_session({"format": "nmm-hri-session", "version": 1, "scene": [], "words": [],
                       "frames": recs})
    scene, rays, skeletons = perceive_recording(s.frames)
    assert len(rays) >= 2 and len(skeletons) == 3
    seen = [o for o in scene.objects if o.cls == "cup"]
    choice = resolve_deictic(rays, seen, max_distance_m=0.2, min_separation=0.5)
    chosen = scene.get(choice.object_id or "")
    assert chosen is not None and chosen.colour == "yellow"
