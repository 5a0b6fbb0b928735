"""The real pose model and the object segmenter on frames rendered by the simulator."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mediapipe")

from nmm_hri.fusion.deictic import resolve_deictic  # noqa: E402
from nmm_hri.perception.geometry import angle_between_deg  # noqa: E402
from nmm_hri.perception.pipeline import Perception  # noqa: E402
from nmm_hri.perception.pose import SkeletonStatus  # noqa: E402
from nmm_hri.sim.world import SimWorld  # noqa: E402


@pytest.fixture(scope="module")
def world():  # type: ignore[no-untyped-def]
    with SimWorld("six_cups", 0) as w:
        yield w


def test_objects_of_the_default_scene() -> None:
    from nmm_hri.bench.perception import object_visibility

    with SimWorld("default", 0) as w:
        frame = w.render_rgbd(noise=True)
        result = Perception().detect_objects(frame, robot_q=w.data.qpos[:6])[1]
        truth = {o.id: o for o in w.scene_state().objects}
        vis = object_visibility(w)
    # bowl_green and plate touch the arm in the image: the self-filter keeps them apart;
    # cup_blue is mostly behind the arm from this camera
    assert vis["cup_blue"] < 0.5
    for oid in ("cup_red", "bowl_green", "plate", "bottle", "rubbish", "towel"):
        t = truth[oid]
        m = min(result, key=lambda o: float(np.linalg.norm(np.subtract(o.position, t.position))))
        assert np.linalg.norm(np.subtract(m.position, t.position)) < 0.02, oid
        assert m.colour == t.colour, (oid, m)
        assert abs(m.height_m - t.height_m) < 0.015 and abs(m.width_m - t.width_m) < 0.03


@pytest.mark.parametrize("target_index", [1, 4])
def test_pose_model_ray_selects_the_pointed_cup(world, target_index: int) -> None:  # type: ignore[no-untyped-def]
    target = world.scene_state().objects[target_index]
    world.human.clear()
    world.human.point_at(target.position, world.time, 1.5)
    world.advance(0.9)
    rays = []
    with Perception() as perception:
        for _ in range(4):
            res = perception.process(world.render_rgbd())
            assert res.person_status is SkeletonStatus.OK, res.status_message
            assert res.ray is not None
            assert angle_between_deg(res.ray.direction, world.pointing_ray().direction) < 8.0
            rays.append(res.ray)
            world.advance(1 / 15)
        cups = [o for o in res.objects if o.cls == "cup"]
    choice = resolve_deictic(rays, cups, max_distance_m=0.2, min_separation=0.5)
    chosen = next(o for o in cups if o.id == choice.object_id)
    assert np.linalg.norm(np.subtract(chosen.position, target.position)) < 0.03
    world.advance(1.0)
