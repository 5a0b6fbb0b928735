"""Perception: RGB-D frames in; objects, skeleton and pointing ray out, with timings.

    with Perception() as perception:
        for result in perception.run(frames):
            result.objects, result.skeleton, result.ray, result.status_message

Each stage reports a status instead of raising on bad input (no depth, no table, an
empty table, no person, two people, an occluded arm, an arm not pointing at the table).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from types import TracebackType

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import PointingRay, RGBDFrame, SceneObject, Skeleton
from nmm_hri.perception.classify import is_container
from nmm_hri.perception.detector import GeometryClassifier, ObjectClassifier
from nmm_hri.perception.enhance import Enhancement, EnhancerConfig, LowLightEnhancer
from nmm_hri.perception.geometry import backproject, transform_points
from nmm_hri.perception.objects import (
    SelfFilter,
    TableStatus,
    TabletopConfig,
    TabletopResult,
    TabletopSegmenter,
)
from nmm_hri.perception.pose import (
    Keypoints2D,
    MediaPipePose,
    PoseBackend,
    SkeletonConfig,
    SkeletonLifter,
    SkeletonResult,
    SkeletonStatus,
)
from nmm_hri.perception.self_filter import RobotCapsules
from nmm_hri.perception.tracker import ObjectTracker, TrackerConfig


@dataclass(frozen=True)
class PerceptionConfig:
    tabletop: TabletopConfig = field(default_factory=TabletopConfig)
    skeleton: SkeletonConfig = field(default_factory=SkeletonConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    track_objects: bool = True
    objects_every_n: int = 1  # segment the table every n-th frame (objects move slowly)
    # ... and only when the scene changed: the depth moved by scene_change_m at
    # scene_change_samples of a coarse grid of pixels, the robot moved, or what it holds
    # changed; at least every objects_max_age frames anyway (0: every frame)
    objects_max_age: int = 30
    scene_change_m: float = 0.04
    scene_change_samples: int = 4
    scene_change_grid_px: int = 8
    people: bool = True  # run the pose model at all
    second_person_every_n: int = 10  # look for a second person every n frames (0: never)
    second_person_min_visibility: float = 0.8
    # MediaPipe's tracking mode: the person detector runs only when the track is lost
    # (pose 80 -> 55 ms under load, ray error 2.3 -> 1.6 degrees on 30 clutter trials);
    # its own landmark filter stays off: it lagged, and its wrist drifted on held poses
    video: bool = True
    video_smoothing: bool | None = False  # None: on in tracking mode
    self_filter_margin_m: float = 0.015  # robot link capsules are padded by this
    enhance_low_light: bool = True  # gain, denoise, average dark frames before the pose model
    enhancer: EnhancerConfig = field(default_factory=EnhancerConfig)
    # an enhanced frame noisier than this (grey levels, before the denoise) is not given
    # to the pose model: in the dark its guesses are wild rays; a few more frames of
    # averaging while the person holds still bring the noise down
    max_pose_noise_grey: float = 30.0


@dataclass(frozen=True)
class _SceneKey:
    """What the last segmented frame looked like (for skipping unchanged frames)."""

    depth: npt.NDArray[np.float32]  # coarse grid of the depth image
    robot_q: tuple[float, ...] | None
    holding: str | None
    workspace: npt.NDArray[np.bool_]  # grid samples inside the workspace box


@dataclass(frozen=True)
class StageTimings:
    """Milliseconds spent per stage on one frame."""

    objects_ms: float = 0.0
    pose_ms: float = 0.0
    lift_ms: float = 0.0
    second_person_ms: float = 0.0
    enhance_ms: float = 0.0

    @property
    def total_ms(self) -> float:
        return (self.objects_ms + self.pose_ms + self.lift_ms + self.second_person_ms
                + self.enhance_ms)


@dataclass(frozen=True)
class PerceptionResult:
    t: float
    objects: tuple[SceneObject, ...]
    skeleton: Skeleton | None
    ray: PointingRay | None
    table_status: TableStatus
    person_status: SkeletonStatus
    messages: tuple[str, ...] = ()
    timings: StageTimings = field(default_factory=StageTimings)
    enhancement: Enhancement | None = None  # what low-light enhancement did (None: off)

    @property
    def ok(self) -> bool:
        return self.table_status is TableStatus.OK and self.person_status is SkeletonStatus.OK

    @property
    def status_message(self) -> str:
        """What the UI can show: empty when all is well."""
        return "; ".join(self.messages)


class Perception:
    """Objects + skeleton + pointing ray per RGBDFrame (same code for sim and RealSense)."""

    def __init__(self, config: PerceptionConfig | None = None, *,
                 pose: PoseBackend | None = None, classifier: ObjectClassifier | None = None,
                 self_filter: SelfFilter | None = None, second_pose: PoseBackend | None = None,
                 seed: int = 0) -> None:
        self.config = config or PerceptionConfig()
        cfg = self.config
        self.segmenter = TabletopSegmenter(cfg.tabletop, self_filter=self_filter, seed=seed)
        self.classifier = classifier or GeometryClassifier()
        self.tracker = ObjectTracker(cfg.tracker)
        self.lifter = SkeletonLifter(cfg.skeleton)
        self.enhancer = LowLightEnhancer(cfg.enhancer)
        self._pose = pose
        self._second_pose = second_pose
        self._frame_index = 0
        self._objects: tuple[SceneObject, ...] = ()
        self._table = TabletopResult(TableStatus.NO_DEPTH, (), None, "no frame yet")
        self._two_people_until = -1
        self._objects_key: _SceneKey | None = None
        self._objects_age = 0
        self.objects_skipped = 0  # frames whose objects came from an unchanged scene

    @property
    def pose(self) -> PoseBackend:
        if self._pose is None:
            self._pose = MediaPipePose(video=self.config.video,
                                       smooth=self.config.video_smoothing)
        return self._pose

    def close(self) -> None:
        for p in (self._pose, self._second_pose):
            if p is not None:
                p.close()

    def __enter__(self) -> Perception:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ---------------------------------------------------------------- objects
    def detect_objects(self, frame: RGBDFrame, *, holding: str | None = None,
                       gripper_position: Sequence[float] | None = None,
                       skeleton: Skeleton | None = None,
                       robot_q: Sequence[float] | None = None,
                       robot_mask: npt.NDArray[np.bool_] | None = None,
                       ) -> tuple[TabletopResult, tuple[SceneObject, ...]]:
        """Objects on the table. robot_q (6 joint angles, rad) removes the arm's own points
        (capsules from forward kinematics); robot_mask ((H, W) bool) removes its pixels."""
        sf = (RobotCapsules.from_joints(robot_q, self.config.self_filter_margin_m)
              if robot_q is not None else None)
        table = self.segmenter.segment(frame, exclude=arm_capsules(skeleton),
                                       self_filter=sf, robot_mask=robot_mask)
        labels = self.classifier.classify(frame, table.objects)
        detections = [
            SceneObject(id=f"det{i}", cls=cls, colour=m.colour, position=m.position,
                        height_m=m.height_m, width_m=m.width_m, is_container=is_container(cls))
            for i, (m, (cls, _)) in enumerate(zip(table.objects, labels, strict=True))
        ]
        if self.config.track_objects:
            objs = self.tracker.update(detections, holding=holding,
                                       gripper_position=gripper_position)
        else:
            objs = tuple(detections)
        return table, objs

    # ---------------------------------------------------------------- per frame
    def process(self, frame: RGBDFrame, *, holding: str | None = None,
                gripper_position: Sequence[float] | None = None,
                robot_q: Sequence[float] | None = None,
                robot_mask: npt.NDArray[np.bool_] | None = None) -> PerceptionResult:
        """One frame. holding / gripper_position keep a held object's id; robot_q (the
        arm's 6 joint angles, rad) and/or robot_mask ((H, W) bool) filter the robot out."""
        cfg = self.config
        i = self._frame_index
        self._frame_index += 1
        messages: list[str] = []
        pose_ms = lift_ms = second_ms = enhance_ms = 0.0
        enhancement: Enhancement | None = None
        sk = SkeletonResult(SkeletonStatus.NO_PERSON, None, None, None, "pose disabled")
        t0 = time.perf_counter()
        if cfg.people:
            rgb = np.asarray(frame.colour)
            if cfg.enhance_low_light:
                rgb, enhancement = self.enhancer(rgb)
                enhance_ms = (time.perf_counter() - t0) * 1e3
                t0 = time.perf_counter()
            too_dark = (enhancement is not None and enhancement.applied
                        and enhancement.noise_grey > cfg.max_pose_noise_grey)
            kp = None if too_dark else self.pose.detect(rgb)
            t1 = time.perf_counter()
            sk = self.lifter.process(frame, kp)
            if too_dark:
                sk = SkeletonResult(SkeletonStatus.TOO_DARK, None, None, None,
                                    "it is too dark to see you: hold still a moment")
            t2 = time.perf_counter()
            pose_ms, lift_ms = (t1 - t0) * 1e3, (t2 - t1) * 1e3
            if kp is not None and cfg.second_person_every_n > 0 \
                    and i % cfg.second_person_every_n == 0:
                if self._second_person(frame, rgb, kp, robot_q, robot_mask):
                    self._two_people_until = i + cfg.second_person_every_n
                second_ms = (time.perf_counter() - t2) * 1e3
            if kp is not None and i < self._two_people_until:
                sk = SkeletonResult(SkeletonStatus.TWO_PEOPLE, sk.skeleton, None, sk.keypoints,
                                    "I see two people: only one of you should point")
        t3 = time.perf_counter()
        if i % max(1, cfg.objects_every_n) == 0:
            if self._scene_changed(frame, robot_q, holding, robot_mask):
                self._table, self._objects = self.detect_objects(
                    frame, holding=holding, gripper_position=gripper_position,
                    skeleton=sk.skeleton, robot_q=robot_q, robot_mask=robot_mask)
            else:
                self.objects_skipped += 1
        objects_ms = (time.perf_counter() - t3) * 1e3
        if self._table.status is not TableStatus.OK:
            messages.append(self._table.message)
        if cfg.people and sk.status is not SkeletonStatus.OK:
            messages.append(sk.message)
        ray = sk.ray if sk.status is SkeletonStatus.OK else None
        return PerceptionResult(
            t=frame.t, objects=self._objects, skeleton=sk.skeleton, ray=ray,
            table_status=self._table.status, person_status=sk.status,
            messages=tuple(m for m in messages if m),
            timings=StageTimings(objects_ms, pose_ms, lift_ms, second_ms, enhance_ms),
            enhancement=enhancement)

    def _scene_changed(self, frame: RGBDFrame, robot_q: Sequence[float] | None,
                       holding: str | None, robot_mask: npt.NDArray[np.bool_] | None) -> bool:
        """Whether the table must be segmented again. The tracker keeps the objects of an
        unchanged scene, so a person holding a pointing pose costs no segmentation. A
        hand over the table or a moving arm changes the depth inside the workspace, and
        so does a new object; sensor noise (a few mm there) does not, nor does anything
        outside the workspace (the far floor, whose noise is centimetres)."""
        cfg = self.config
        g = max(1, cfg.scene_change_grid_px)
        depth = np.array(frame.depth_m[g // 2::g, g // 2::g], dtype=np.float32)
        q = tuple(float(v) for v in robot_q) if robot_q is not None else None
        last = self._objects_key
        self._objects_age += 1
        changed = (last is None or cfg.objects_max_age <= 0 or robot_mask is not None
                   or self._objects_age >= cfg.objects_max_age
                   or last.depth.shape != depth.shape or last.holding != holding
                   or (last.robot_q is None) != (q is None)
                   or (q is not None and last.robot_q is not None
                       and max(abs(a - b) for a, b in zip(q, last.robot_q, strict=False))
                       > 1e-3))
        if not changed and last is not None:
            valid = last.workspace & (depth > 0.05)
            moved = np.count_nonzero(np.abs(depth - last.depth)[valid] > cfg.scene_change_m)
            changed = moved >= cfg.scene_change_samples
        if changed:
            self._objects_age = 0
            self._objects_key = _SceneKey(depth, q, holding,
                                          self._workspace_mask(frame, depth, g))
        return changed

    def _workspace_mask(self, frame: RGBDFrame, depth: npt.NDArray[np.float32], g: int
                        ) -> npt.NDArray[np.bool_]:
        """The coarse depth samples whose points lie in the segmenter's workspace box."""
        ws = self.config.tabletop
        rows, cols = np.mgrid[g // 2: g // 2 + g * depth.shape[0]: g,
                              g // 2: g // 2 + g * depth.shape[1]: g]
        ok = (depth > 0.05) & (depth < ws.max_range_m)
        pts = transform_points(frame.T_base_camera,
                               backproject(cols[ok], rows[ok], depth[ok], frame.intrinsics))
        inside = np.all((pts >= ws.workspace_min) & (pts <= ws.workspace_max), axis=1)
        mask = np.zeros(depth.shape, bool)
        mask[ok] = inside
        return mask

    def run(self, frames: Iterable[RGBDFrame]) -> Iterator[PerceptionResult]:
        for frame in frames:
            yield self.process(frame)

    def _second_person(self, frame: RGBDFrame, rgb: npt.NDArray[np.uint8], kp: Keypoints2D,
                       robot_q: Sequence[float] | None = None,
                       robot_mask: npt.NDArray[np.bool_] | None = None) -> bool:
        """Blank the first person and look again. The pose model takes a robot arm for a
        person at times: a "person" whose shoulders lie on the robot (its pixel mask, or
        within 5 cm of its link capsules) is no person. rgb: the (enhanced) colour image."""
        if self._second_pose is None:
            self._second_pose = MediaPipePose(video=False)
        img = np.array(rgb, copy=True)
        u0, v0, u1, v1 = kp.bbox()
        mu, mv = 0.25 * (u1 - u0) + 10, 0.25 * (v1 - v0) + 10
        h, w = img.shape[:2]
        img[max(0, int(v0 - mv)): min(h, int(v1 + mv)),
            max(0, int(u0 - mu)): min(w, int(u1 + mu))] = 0
        other = self._second_pose.detect(img)
        if other is None:
            return False
        names = ("left_shoulder", "right_shoulder")
        vis = [other.visibility.get(n, 0.0) for n in names]
        if min(vis) < self.config.second_person_min_visibility:
            return False
        if robot_mask is not None:
            for n in names:
                u, v = (int(round(c)) for c in other.uv[n])
                if 0 <= v < robot_mask.shape[0] and 0 <= u < robot_mask.shape[1] \
                        and robot_mask[v, u]:
                    return False
        if robot_q is not None:
            caps = RobotCapsules.from_joints(robot_q, margin_m=0.05)
            for n in names:
                p = self.lifter.lift_point(frame, *other.uv[n])
                if p is not None and bool(caps(p[None])[0]):
                    return False
        return True


def arm_capsules(skeleton: Skeleton | None, radius_m: float = 0.06,
                 hand_m: float = 0.12) -> list[tuple[tuple[float, float, float],
                                                     tuple[float, float, float], float]]:
    """Capsules around the user's arms and hands (base frame), to keep them out of the
    objects on the table."""
    if skeleton is None:
        return []
    out = []
    for side in ("left", "right"):
        s = skeleton.joints.get(f"{side}_shoulder")
        e = skeleton.joints.get(f"{side}_elbow")
        if s is not None and e is not None:
            out.append(((float(s[0]), float(s[1]), float(s[2])),
                        (float(e[0]), float(e[1]), float(e[2])), radius_m))
        e = skeleton.joints.get(f"{side}_elbow")
        w = skeleton.joints.get(f"{side}_wrist")
        if e is None or w is None:
            continue
        ev, wv = np.asarray(e), np.asarray(w)
        d = wv - ev
        n = float(np.linalg.norm(d))
        if n < 1e-6:
            continue
        tip = wv + d / n * hand_m
        out.append(((float(ev[0]), float(ev[1]), float(ev[2])),
                    (float(tip[0]), float(tip[1]), float(tip[2])), radius_m))
    return out
