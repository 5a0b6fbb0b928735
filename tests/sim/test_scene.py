"""The scene builds, steps without warnings, reports truth, renders sane depth, points."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from nmm_hri.robot.kinematics import Q_HOME, fk_flange, fk_tool, ik_flange
from nmm_hri.sim.human import ray_distance_to_point
from nmm_hri.sim.layouts import make_layout, random_layout
from nmm_hri.sim.world import SimWorld
from nmm_hri.vocabulary import default_vocabulary


@pytest.fixture(scope="module")
def world() -> SimWorld:
    w = SimWorld("default")
    yield w
    w.close()


def test_zero_pose_flange_matches_published_dh() -> None:
    assert np.allclose(fk_flange([0.0] * 6)[:3, 3], (-0.45675, -0.22315, 0.0665), atol=1e-6)


def test_ik_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = fk_flange(q)
        sols = ik_flange(T)
        assert sols
        assert max(np.abs(fk_flange(s) - T).max() for s in sols) < 1e-8


def test_sim_chain_matches_kinematics(world: SimWorld) -> None:
    assert np.allclose(world.tcp_pose(), fk_tool(world.data.qpos[:6]), atol=1e-6)
    assert np.allclose(world.data.qpos[:6], Q_HOME, atol=1e-3)


@pytest.mark.parametrize("layout", ["default", "six_cups", "random"])
def test_every_layout_steps_without_warnings(layout: str) -> None:
    w = SimWorld(layout, seed=3)
    w.advance(1.0)
    assert all(int(wn.number) == 0 for wn in w.data.warning), "MuJoCo warned"
    for o in w.scene_state().objects:
        assert 0.15 <= math.hypot(*o.position[:2]) <= 0.48, o.id
        assert w.upright(o.id)
    w.close()


def test_scene_state_names_are_in_the_vocabulary(world: SimWorld) -> None:
    vocab = default_vocabulary()
    scene = world.scene_state()
    assert {"cup_red", "cup_blue", "bowl_green", "bowl_yellow", "plate", "bottle", "towel",
            "rubbish", "bin"} <= scene.ids
    for o in scene.objects:
        assert vocab.classify(o.cls) is not None or o.cls in ("rubbish",), o.cls
        assert o.height_m > 0 and o.width_m > 0
    cup = scene.get("cup_red")
    assert cup is not None and abs(cup.height_m - 0.09) < 0.005 and abs(cup.width_m - 0.07) < 1e-6
    assert scene.holding is None


def test_six_cups_are_25_cm_apart() -> None:
    spec = make_layout("six_cups")
    pts = np.array([(o.x, o.y) for o in spec.objects])
    assert len(pts) == 6
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(6)
    assert np.all(d.min(axis=1) >= 0.249)


def test_random_layouts_are_reproducible() -> None:
    assert random_layout(5) == random_layout(5)
    assert random_layout(5) != random_layout(6)


def test_rgbd_depth_is_metric_and_aligned(world: SimWorld) -> None:
    frame = world.render_rgbd(noise=False)
    assert frame.colour.shape == (480, 640, 3) and frame.depth_m.shape == (480, 640)
    assert abs(frame.intrinsics.fx - 615) < 5
    # the table top below the middle of the image lies at z = 0 in the base frame
    K = frame.intrinsics
    v, u = np.mgrid[0:480:8, 0:640:8]
    z = frame.depth_m[v, u]
    ok = z > 0
    pts_cam = np.stack([(u[ok] - K.cx) / K.fx * z[ok], (v[ok] - K.cy) / K.fy * z[ok], z[ok]], 1)
    pts = pts_cam @ frame.T_base_camera[:3, :3].T + frame.T_base_camera[:3, 3]
    on_table = (np.abs(pts[:, 2]) < 0.003).mean()
    assert on_table > 0.15, "too few pixels on the table plane"
    # a cup's centre projects onto pixels whose depth is near its distance
    cup = world.scene_state().get("cup_red")
    assert cup is not None
    p = np.linalg.inv(frame.T_base_camera) @ np.array([*cup.position, 1.0])
    uu, vv = int(K.fx * p[0] / p[2] + K.cx), int(K.fy * p[1] / p[2] + K.cy)
    assert abs(float(frame.depth_m[vv, uu]) - p[2]) < 0.06


def test_depth_noise_and_holes() -> None:
    from nmm_hri.sim.world import DepthNoise

    w = SimWorld("default", depth_noise=DepthNoise(hole_fraction=0.05))
    clean = w.render_rgbd(noise=False).depth_m
    noisy = w.render_rgbd().depth_m
    holes = (noisy == 0) & (clean > 0)
    assert 0.03 < holes.mean() < 0.08
    both = (noisy > 0) & (clean > 0)
    assert 0.0005 < float(np.abs(noisy[both] - clean[both]).mean()) < 0.02
    w.close()


def test_pointing_ray_hits_the_target_over_its_time_course(world: SimWorld) -> None:
    target = world.scene_state().get("bowl_green")
    assert target is not None
    t0 = world.time + 0.5
    world.human.point_at(target.position, t_start=t0, duration=1.0, raise_s=0.5, lower_s=0.5)
    rest = world.pointing_ray(t0 - 0.1)
    assert ray_distance_to_point(rest, target.position) > 0.05 or not rest.still
    hold = world.pointing_ray(t0 + 1.0)
    assert hold.still and ray_distance_to_point(hold, target.position) < 1e-6
    sk = world.skeleton(t0 + 1.0)
    for name in ("nose", "right_shoulder", "right_elbow", "right_wrist", "left_eye"):
        assert name in sk.joints
    assert not world.pointing_ray(t0 + 2.5).still
    world.advance(1.2)  # the rendered arm follows the script
    mujoco.mj_forward(world.model, world.data)
    b = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_BODY, "h_r_fore")
    elbow_now = world.skeleton().joints["right_elbow"]
    assert np.allclose(world.data.xpos[b], elbow_now, atol=1e-3)
    world.human.clear()
