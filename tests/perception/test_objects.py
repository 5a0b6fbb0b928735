"""Tabletop segmentation on synthetic frames: positions, sizes, colours, classes, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from nmm_hri.messages import RGBDFrame
from nmm_hri.perception import TableStatus, TabletopSegmenter, classify
from nmm_hri.perception.synthetic import Primitive, look_at, render_synthetic

SCENE = [
    Primitive("cylinder", 0.35, -0.07, 0.09, 0.035, rgb=(190, 27, 27)),  # red cup
    Primitive("cylinder", 0.20, 0.00, 0.015, 0.085, rgb=(250, 250, 250)),  # white plate
    Primitive("box", 0.30, 0.20, 0.035, 0.02, 0.02, yaw=0.3, rgb=(158, 101, 57)),  # rubbish
    Primitive("box", 0.40, 0.30, 0.025, 0.05, 0.0275, yaw=0.6, rgb=(255, 159, 202)),  # towel
    Primitive("cylinder", 0.42, -0.25, 0.15, 0.03, rgb=(199, 106, 22)),  # orange bottle
]
NAMES = [("red", None), ("white", "plate"), ("brown", "rubbish"), ("pink", "towel"),
         ("orange", "bottle")]


@pytest.fixture(scope="module")
def result():  # type: ignore[no-untyped-def]
    return TabletopSegmenter().segment(render_synthetic(SCENE))


def test_every_object_found_with_centimetre_accuracy(result) -> None:  # type: ignore[no-untyped-def]
    assert result.status is TableStatus.OK
    assert len(result.objects) == len(SCENE)
    for prim in SCENE:
        truth = np.array([prim.x, prim.y, prim.height / 2])
        m = min(result.objects, key=lambda o: float(np.linalg.norm(np.array(o.position) - truth)))
        assert np.linalg.norm(np.array(m.position) - truth) < 0.01
        assert m.height_m == pytest.approx(prim.height, abs=0.006)
        assert m.width_m == pytest.approx(prim.width, abs=0.01)


def test_colours_and_classes(result) -> None:  # type: ignore[no-untyped-def]
    for prim, (colour, cls) in zip(SCENE, NAMES, strict=True):
        m = min(result.objects, key=lambda o: np.hypot(o.position[0] - prim.x,
                                                        o.position[1] - prim.y))
        assert m.colour == colour
        if cls is not None:  # a solid cylinder is no cup (no inside to see)
            assert classify(m)[0] == cls


def test_empty_table_and_no_depth() -> None:
    seg = TabletopSegmenter()
    empty = seg.segment(render_synthetic([]))
    assert empty.status is TableStatus.EMPTY and empty.objects == ()
    frame = render_synthetic([])
    blank = RGBDFrame(frame.colour, np.zeros_like(frame.depth_m), frame.intrinsics,
                      frame.T_base_camera, 0.0)
    assert TabletopSegmenter().segment(blank).status is TableStatus.NO_DEPTH


def test_no_table_when_only_a_wall_is_seen() -> None:
    frame = render_synthetic([Primitive("box", 0.5, 0.0, 0.4, 0.02, 0.6)],
                             table_half_extent=(0.0, 0.0))
    assert TabletopSegmenter().segment(frame).status is TableStatus.NO_TABLE


def test_an_object_whose_bottom_is_hidden_is_found_and_a_hovering_one_is_not() -> None:
    # the camera looks along about (0.62, 0.78): the bottle stands behind the box, its
    # lower 8 cm hidden; the small box floats 12 cm over open table (a hand, a gripper)
    box = Primitive("box", 0.30, 0.00, 0.15, 0.05, 0.05, rgb=(40, 40, 40))
    bottle = Primitive("cylinder", 0.387, 0.109, 0.20, 0.03, rgb=(199, 106, 22))
    hover = Primitive("box", 0.20, -0.30, 0.05, 0.03, 0.03, z0=0.12, rgb=(220, 180, 150))
    res = TabletopSegmenter().segment(render_synthetic([box, bottle, hover]))
    near = {name: [o for o in res.objects
                   if np.hypot(o.position[0] - p.x, o.position[1] - p.y) < 0.03]
            for name, p in (("box", box), ("bottle", bottle), ("hover", hover))}
    assert len(near["box"]) == 1 and len(near["bottle"]) == 1 and near["hover"] == []
    assert near["bottle"][0].height_m == pytest.approx(0.20, abs=0.01)


def test_a_hollow_container_is_one_object() -> None:
    # a bin of four 4 mm walls seen from the simulated camera's pose with its depth
    # noise: the walls along the viewing direction show only sparse rim points, yet it
    # is one object, not its near and far walls (before the fix: split on 3 of 8 seeds)
    walls = [Primitive("box", 0.30, 0.08 * s, 0.12, 0.08, 0.002) for s in (-1, 1)] + \
        [Primitive("box", 0.30 + 0.08 * s, 0.0, 0.12, 0.002, 0.08) for s in (-1, 1)]
    lit = render_synthetic(walls, T_base_camera=look_at((0.45, -1.45, 1.05),
                                                        (0.50, 0.05, 0.12)))
    z = lit.depth_m
    for seed in range(8):
        noise = np.random.default_rng(seed).normal(0.0, 1.0, z.shape) * (0.001 + 0.002 * z**2)
        frame = RGBDFrame(lit.colour, (z + noise * (z > 0)).astype(np.float32),
                          lit.intrinsics, lit.T_base_camera, 0.0)
        res = TabletopSegmenter().segment(frame)
        assert len(res.objects) == 1, seed
        assert res.objects[0].width_m == pytest.approx(0.16, abs=0.015)
        assert res.objects[0].hollow
