"""Perception wired to the rest of the pipeline: a scene for planning, rays for fusion.

    scene = perceive_scene(world)                 # a SimWorld: renders a few frames
    scene = perceive_scene(frames)                # RGBDFrames or RecordedFrames
    source = FrameRaySource(sink=fuser.add_ray)   # CommandFuser.add_ray
    for frame in frames: source.push(frame, robot_q=q)
    scene, rays, skeletons = perceive_recording(session.frames)   # `nmm-hri replay`
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import PointingRay, RGBDFrame, SceneState, Skeleton
from nmm_hri.perception.pipeline import Perception, PerceptionConfig, PerceptionResult
from nmm_hri.perception.recording import RecordedFrame

FrameLike = RGBDFrame | RecordedFrame


def _frames_of(source: Any, n_frames: int) -> list[tuple[RGBDFrame, tuple[float, ...] | None]]:
    if hasattr(source, "render_rgbd") and hasattr(source, "data"):  # a SimWorld
        out: list[tuple[RGBDFrame, tuple[float, ...] | None]] = []
        for i in range(n_frames):
            out.append((source.render_rgbd(), tuple(float(v) for v in source.data.qpos[:6])))
            if i + 1 < n_frames:
                source.advance(1.0 / 30.0)
        return out
    frames = [source] if isinstance(source, RGBDFrame | RecordedFrame) else list(source)
    return [(f.frame, f.robot_q) if isinstance(f, RecordedFrame) else (f, None)
            for f in frames]


def perceive_scene(source: Any, *, n_frames: int = 3, holding: str | None = None,
                   perception: Perception | None = None) -> SceneState:
    """The objects on the table as planning and verification see them.

    source: a SimWorld (n_frames are rendered, the robot filtered out by its joint
    angles), one RGBDFrame / RecordedFrame, or an iterable of them (all are used; a
    RecordedFrame's robot_q filters the robot out). Ids are stable over the frames
    (``cup_red_1``); an empty table gives an empty SceneState.
    """
    own = perception is None
    p = perception or Perception(PerceptionConfig(people=False))
    try:
        objects: tuple[Any, ...] = ()
        for frame, q in _frames_of(source, n_frames):
            _, objects = p.detect_objects(frame, holding=holding, robot_q=q)
        return SceneState(objects=tuple(objects), holding=holding)
    finally:
        if own:
            p.close()


class FrameRaySource:
    """Pointing rays from RGB-D frames, handed to a sink (``CommandFuser.add_ray``).

    push(frame) runs the whole perception (objects, skeleton, ray) on one frame and
    returns its PerceptionResult; when the frame gives a ray, sink(ray) is called. The
    latest objects are in ``scene``; ``status_message`` says why there is no ray.
    """

    def __init__(self, sink: Callable[[PointingRay], None] | None = None, *,
                 perception: Perception | None = None) -> None:
        self.sink = sink
        self.perception = perception or Perception()
        self.rays: list[PointingRay] = []
        self.skeletons: list[Skeleton] = []
        self.last: PerceptionResult | None = None
        self._holding: str | None = None

    def push(self, frame: FrameLike, *, robot_q: Sequence[float] | None = None,
             robot_mask: npt.NDArray[np.bool_] | None = None, holding: str | None = None,
             gripper_position: Sequence[float] | None = None) -> PerceptionResult:
        if isinstance(frame, RecordedFrame):
            robot_q = robot_q if robot_q is not None else frame.robot_q
            frame = frame.frame
        self._holding = holding
        res = self.perception.process(frame, holding=holding,
                                      gripper_position=gripper_position, robot_q=robot_q,
                                      robot_mask=robot_mask)
        self.last = res
        if res.skeleton is not None:
            self.skeletons.append(res.skeleton)
        if res.ray is not None:
            self.rays.append(res.ray)
            if self.sink is not None:
                self.sink(res.ray)
        return res

    def push_world(self, world: Any) -> PerceptionResult:
        """One frame rendered from a SimWorld, the robot filtered out by its joints."""
        return self.push(world.render_rgbd(), robot_q=tuple(float(v) for v in world.data.qpos[:6]))

    @property
    def scene(self) -> SceneState:
        objs = self.last.objects if self.last is not None else ()
        return SceneState(objects=tuple(objs), holding=self._holding)

    @property
    def status_message(self) -> str:
        return self.last.status_message if self.last is not None else "no frame yet"

    def close(self) -> None:
        self.perception.close()

    def __enter__(self) -> FrameRaySource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def perceive_recording(frames: Iterable[FrameLike], *, holding: str | None = None,
                       perception: Perception | None = None
                       ) -> tuple[SceneState, tuple[PointingRay, ...], tuple[Skeleton, ...]]:
    """A recorded session's frames through perception: the scene (objects as last seen;
    tracked over all frames), the pointing rays and the skeletons, in time order."""
    source = FrameRaySource(perception=perception)
    try:
        for f in frames:
            source.push(f, holding=holding)
        return source.scene, tuple(source.rays), tuple(source.skeletons)
    finally:
        if perception is None:
            source.close()
