"""The frame streamer alone: the newest snapshot wins, an unmoved scene is not re-rendered."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("PIL")

from nmm_hri.ui.frames import FrameStreamer  # noqa: E402


class _Published:
    def __init__(self) -> None:
        self.items: list[tuple[dict[str, Any], bytes]] = []
        self.gate = threading.Event()
        self.gate.set()
        self.entered = threading.Event()

    def __call__(self, header: dict[str, Any], jpeg: bytes) -> None:
        self.entered.set()
        self.gate.wait(30)
        self.items.append((header, jpeg))

    def wait(self, n: int, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while len(self.items) < n:
            assert time.monotonic() < deadline, f"{len(self.items)} of {n} frames published"
            time.sleep(0.01)


@pytest.fixture()
def streamer() -> Iterator[tuple[FrameStreamer, _Published, Any]]:
    from nmm_hri.sim.world import SimWorld

    world = SimWorld("default")
    published = _Published()
    fs = FrameStreamer(world.model, 240, 180, published)
    fs.start()
    assert fs.ready.wait(60) and fs.error is None, fs.error
    yield fs, published, world
    fs.close()
    world.close()


def test_a_busy_renderer_skips_to_the_newest_snapshot(
        streamer: tuple[FrameStreamer, _Published, Any]) -> None:
    fs, published, world = streamer
    published.gate.clear()  # the first frame's publish blocks: the renderer is busy
    fs.offer(world.data, {"n": 0})
    assert published.entered.wait(30)
    for n in (1, 2, 3):
        fs.offer(world.data, {"n": n})
    published.gate.set()
    published.wait(2)
    time.sleep(0.2)
    assert [h["n"] for h, _ in published.items] == [0, 3]  # 1 and 2 were replaced
    assert fs.stats.dropped == 2 and fs.stats.offered == 4


def test_an_unmoved_scene_reuses_the_image_and_a_moved_arm_renders_anew(
        streamer: tuple[FrameStreamer, _Published, Any]) -> None:
    fs, published, world = streamer
    fs.offer(world.data, {"n": 0})
    published.wait(1)
    fs.offer(world.data, {"n": 1})
    published.wait(2)
    assert fs.stats.rendered == 1 and fs.stats.reused == 1
    assert published.items[0][1] == published.items[1][1]
    world.data.qpos[0] += 0.3  # the shoulder turns: a different picture
    fs.offer(world.data, {"n": 2})
    published.wait(3)
    assert fs.stats.rendered == 2
    first, moved = published.items[0][1], published.items[2][1]
    assert moved[:2] == b"\xff\xd8" and moved != first
