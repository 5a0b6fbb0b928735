"""The camera stream's own thread: renders snapshots of the world, newest first.

The world thread must not wait for the renderer (~40 ms a frame on a software GL): it
steps the physics of a motion meanwhile. At each frame it hands over a *snapshot* (joint
positions and the person's mocap poses, a few hundred numbers) with the frame's JSON header;
this thread poses its own MjData from it, renders with its own GL context, encodes the
JPEG and publishes. The slot holds one snapshot: a newer one replaces an unrendered one
(counted as dropped), so the page never falls behind. Rendering and JPEG encoding release
the GIL, so the two threads really run on two cores.

A snapshot whose scene did not move since the last rendered image re-sends that image
(with its fresh header) instead of rendering again.
"""

from __future__ import annotations

import io
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

log = logging.getLogger(__name__)

Publish = Callable[[dict[str, Any], bytes], None]
MOVED_EPS = 2e-4  # rad or m: below this in every coordinate, the image is unchanged
REUSE_MAX_S = 2.0  # render afresh at least this often, moved or not
LIVE_FACETS = (12, 6)  # slices and stacks of the live view's round shapes


@dataclass(frozen=True)
class Snapshot:
    """What the renderer needs of the world at one moment (copies, not views)."""

    header: dict[str, Any]
    qpos: npt.NDArray[np.float64]
    mocap_pos: npt.NDArray[np.float64]
    mocap_quat: npt.NDArray[np.float64]
    wall_t: float

    @staticmethod
    def of(data: Any, header: dict[str, Any]) -> Snapshot:
        return Snapshot(header, np.array(data.qpos), np.array(data.mocap_pos),
                        np.array(data.mocap_quat), time.perf_counter())

    def signature(self) -> npt.NDArray[np.float64]:
        return np.concatenate([self.qpos, self.mocap_pos.ravel(), self.mocap_quat.ravel()])


@dataclass
class StreamStats:
    offered: int = 0
    dropped: int = 0  # replaced in the slot before it was rendered
    rendered: int = 0
    reused: int = 0  # the scene had not moved: the last image again
    published: int = 0
    render_s: float = 0.0  # posing + rendering
    encode_s: float = 0.0
    lag_s: float = 0.0  # snapshot -> published, summed

    def to_json(self) -> dict[str, Any]:
        r = max(self.rendered, 1)
        p = max(self.published, 1)
        return {"offered": self.offered, "dropped": self.dropped, "rendered": self.rendered,
                "reused": self.reused, "published": self.published,
                "render_ms_mean": round(1000 * self.render_s / r, 1),
                "encode_ms_mean": round(1000 * self.encode_s / r, 1),
                "lag_ms_mean": round(1000 * self.lag_s / p, 1)}


class FrameStreamer(threading.Thread):
    """Renders the named camera at width x height from offered snapshots and publishes them.

    model: the world's MjModel (only read here). publish(header, jpeg) is called from this
    thread. Start it, wait for `ready`, then offer() from the world thread."""

    def __init__(self, model: Any, width: int, height: int, publish: Publish,
                 camera: str = "rgbd", jpeg_quality: int = 70) -> None:
        super().__init__(name="nmm-hri-frames", daemon=True)
        self.model = model
        self.width, self.height = width, height
        self.camera = camera
        self.jpeg_quality = jpeg_quality
        self._publish = publish
        self._slot: Snapshot | None = None
        self._cv = threading.Condition()
        self._quit = False
        self.ready = threading.Event()
        self.error: str | None = None
        self.stats = StreamStats()
        self.latest_jpeg: bytes | None = None

    # ------------------------------------------------------------------ world thread
    def offer(self, data: Any, header: dict[str, Any]) -> None:
        """Hand over the world's state now (copied); never waits for the renderer."""
        snap = Snapshot.of(data, header)
        with self._cv:
            if self._slot is not None:
                self.stats.dropped += 1
            self._slot = snap
            self.stats.offered += 1
            self._cv.notify()

    def close(self, timeout_s: float = 5.0) -> None:
        with self._cv:
            self._quit = True
            self._cv.notify()
        if self.is_alive():
            self.join(timeout_s)

    # ------------------------------------------------------------------ this thread
    def run(self) -> None:
        try:
            renderer, data = self._setup()
        except Exception as exc:  # the page shows the error; the world goes on without images
            log.exception("the camera renderer could not start")
            self.error = f"{type(exc).__name__}: {exc}"
            self.ready.set()
            return
        self.ready.set()
        last_sig: npt.NDArray[np.float64] | None = None
        last_render = 0.0
        try:
            while True:
                with self._cv:
                    while self._slot is None and not self._quit:
                        self._cv.wait()
                    if self._quit:
                        return
                    snap, self._slot = self._slot, None
                assert snap is not None
                sig = snap.signature()
                now = time.perf_counter()
                if (self.latest_jpeg is not None and last_sig is not None
                        and sig.shape == last_sig.shape
                        and float(np.max(np.abs(sig - last_sig))) < MOVED_EPS
                        and now - last_render < REUSE_MAX_S):
                    self.stats.reused += 1
                else:
                    self.latest_jpeg = self._render(renderer, data, snap)
                    last_sig, last_render = sig, now
                self._publish(snap.header, self.latest_jpeg)
                self.stats.published += 1
                self.stats.lag_s += time.perf_counter() - snap.wall_t
        except Exception as exc:
            log.exception("the camera renderer failed")
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            renderer.close()

    def _setup(self) -> tuple[Any, Any]:
        import mujoco

        # Cheaper on a software GL, and no different at 480x360: no multisampling (half the
        # cost) and coarser spheres, capsules and cylinders (12x6 instead of 28x16 facets:
        # 18.5 -> ~11 ms of CPU a frame). Both are read when the context is made, so the
        # model's own values are put back at once. The GL context is this thread's own.
        quality = self.model.vis.quality
        saved = (int(quality.offsamples), int(quality.numslices), int(quality.numstacks))
        quality.offsamples, quality.numslices, quality.numstacks = 0, *LIVE_FACETS
        try:
            renderer = mujoco.Renderer(self.model, self.height, self.width)
        finally:
            quality.offsamples, quality.numslices, quality.numstacks = saved
        return renderer, mujoco.MjData(self.model)

    def _render(self, renderer: Any, data: Any, snap: Snapshot) -> bytes:
        import mujoco
        from PIL import Image

        t0 = time.perf_counter()
        data.qpos[:] = snap.qpos
        data.mocap_pos[:] = snap.mocap_pos
        data.mocap_quat[:] = snap.mocap_quat
        mujoco.mj_kinematics(self.model, data)  # body, geom and site poses
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_camlight(self.model, data)  # camera and light poses
        renderer.update_scene(data, camera=self.camera)
        rgb = np.asarray(renderer.render(), dtype=np.uint8)
        t1 = time.perf_counter()
        buf = io.BytesIO()
        Image.fromarray(rgb).save(buf, "JPEG", quality=self.jpeg_quality)
        self.stats.render_s += t1 - t0
        self.stats.encode_s += time.perf_counter() - t1
        self.stats.rendered += 1
        return buf.getvalue()
