"""The human skeleton in 3D and the forearm pointing ray, from colour + aligned depth.

2D keypoints come from a `PoseBackend` (MediaPipe Pose, the 0.10.21 release that ships its
models, by default). Each keypoint is lifted to 3D from the depth image (a robust near
depth in a small window, so holes and the table behind a thin forearm do not matter),
pushed back by the limb radius to the joint centre, and moved into the base frame.

Left and right are decided in 3D, not from the pose model's labels (on rendered people
and on people seen from behind it swaps them): the user faces the workspace, so their
right is ``forward x up`` with forward pointing from their shoulders to
``facing_point``. A forearm pointing at the camera is foreshortened and its depth
unreliable; the lifted wrist is then moved along its pixel ray so the forearm keeps the
length seen on good frames.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import MissingExtraError
from nmm_hri.messages import PointingRay, RGBDFrame, Skeleton, vec3
from nmm_hri.perception.geometry import backproject, transform_points

F64 = npt.NDArray[np.float64]

# MediaPipe Pose landmark indices (the model's own left/right; re-decided in 3D below).
MP_LANDMARKS: dict[str, int] = {
    "nose": 0, "left_eye": 2, "right_eye": 5, "left_ear": 7, "right_ear": 8,
    "left_shoulder": 11, "right_shoulder": 12, "left_elbow": 13, "right_elbow": 14,
    "left_wrist": 15, "right_wrist": 16, "left_index": 19, "right_index": 20,
    "left_hip": 23, "right_hip": 24,
}
_PAIRS = ("shoulder", "elbow", "wrist", "index", "hip", "eye", "ear")


@dataclass(frozen=True)
class Keypoints2D:
    """One person's 2D keypoints: name -> (u, v) pixels and a visibility in [0, 1]."""

    uv: dict[str, tuple[float, float]]
    visibility: dict[str, float]

    def bbox(self) -> tuple[float, float, float, float]:
        us = [p[0] for p in self.uv.values()]
        vs = [p[1] for p in self.uv.values()]
        return (min(us), min(vs), max(us), max(vs))


class PoseBackend(Protocol):
    """A 2D human pose estimator on (H, W, 3) uint8 RGB images."""

    def detect(self, rgb: npt.NDArray[np.uint8]) -> Keypoints2D | None: ...

    def close(self) -> None: ...


class MediaPipePose:
    """MediaPipe Pose (mediapipe==0.10.21, model_complexity=1: the model inside the wheel).

    video=True uses the tracker between frames (faster, steadier); False treats every
    image on its own. smooth: MediaPipe's landmark filter (default: on in video mode).
    """

    def __init__(self, *, video: bool = True, smooth: bool | None = None,
                 min_detection_confidence: float = 0.5,
                 min_tracking_confidence: float = 0.5) -> None:
        try:
            import mediapipe as mp
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise MissingExtraError("mediapipe", "vision") from exc
        if not hasattr(mp, "solutions"):  # pragma: no cover
            raise MissingExtraError("mediapipe==0.10.21", "vision")
        self._pose = mp.solutions.pose.Pose(
            static_image_mode=not video, model_complexity=1,
            smooth_landmarks=video if smooth is None else smooth,
            enable_segmentation=False, min_detection_confidence=min_detection_confidence,
            min_tracking_confidence=min_tracking_confidence)

    def detect(self, rgb: npt.NDArray[np.uint8]) -> Keypoints2D | None:
        h, w = rgb.shape[:2]
        res = self._pose.process(np.ascontiguousarray(rgb))
        if res.pose_landmarks is None:
            return None
        lm = res.pose_landmarks.landmark
        uv = {n: (float(lm[i].x) * w - 0.5, float(lm[i].y) * h - 0.5)
              for n, i in MP_LANDMARKS.items()}
        vis = {n: float(lm[i].visibility) for n, i in MP_LANDMARKS.items()}
        return Keypoints2D(uv, vis)

    def close(self) -> None:
        self._pose.close()


class SkeletonStatus(enum.StrEnum):
    OK = "ok"
    NO_PERSON = "no_person"
    TWO_PEOPLE = "two_people"
    ARM_NOT_VISIBLE = "arm_not_visible"  # the pointing arm is occluded or out of view
    NO_DEPTH = "no_depth"  # no depth under the arm's keypoints
    NOT_POINTING = "not_pointing"  # the forearm does not point at the table
    TOO_DARK = "too_dark"  # the colour image is too noisy for the pose model (yet)


@dataclass(frozen=True)
class SkeletonConfig:
    arm: str = "right"  # "right", "left", or "raised" (whichever wrist is higher)
    facing_point: tuple[float, float, float] = (0.3, 0.0, 0.0)  # where the user looks
    depth_window_px: int = 5
    near_percentile: float = 25.0  # of the depths in the window: the limb, not behind it
    limb_radius_m: float = 0.035  # visible surface -> joint centre, along the viewing ray
    max_depth_jump_m: float = 0.25  # a keypoint's depth this far from the shoulder's: bad
    min_visibility: float = 0.1
    forearm_length_m: float = 0.25  # prior; updated from frames with a clear forearm
    length_tolerance: float = 0.3  # relative error of the lifted forearm before repair
    smoothing_alpha: float = 0.5  # exponential smoothing of elbow and wrist (1: none)
    still_window_s: float = 0.35
    still_cone_deg: float = 4.0
    table_z: float = 0.0  # a pointing ray must hit this plane ahead of the hand ...
    max_reach_m: float = 1.2  # ... within this distance of the base


@dataclass(frozen=True)
class SkeletonResult:
    status: SkeletonStatus
    skeleton: Skeleton | None
    ray: PointingRay | None
    keypoints: Keypoints2D | None = None
    message: str = ""


def _unit(v: F64) -> F64:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


@dataclass
class _Smoother:
    alpha: float
    state: dict[str, F64] = field(default_factory=dict)
    t: float | None = None

    def __call__(self, name: str, p: F64) -> F64:
        prev = self.state.get(name)
        out = p if prev is None else self.alpha * p + (1.0 - self.alpha) * prev
        self.state[name] = out
        return out

    def reset(self) -> None:
        self.state.clear()


class SkeletonLifter:
    """2D keypoints + aligned depth -> Skeleton (base frame) and the forearm PointingRay."""

    def __init__(self, config: SkeletonConfig | None = None) -> None:
        self.config = config or SkeletonConfig()
        self._smooth = _Smoother(self.config.smoothing_alpha)
        self._history: deque[tuple[float, F64]] = deque()
        self._forearm_m = self.config.forearm_length_m
        self._last_t: float | None = None

    def reset(self) -> None:
        self._smooth.reset()
        self._history.clear()
        self._last_t = None

    # ---------------------------------------------------------------- lifting
    def lift_point(self, frame: RGBDFrame, u: float, v: float) -> F64 | None:
        """A keypoint's 3D joint centre in the base frame, or None without depth under it."""
        cfg = self.config
        d = frame.depth_m
        h, w = d.shape
        ui, vi = int(round(u)), int(round(v))
        if not (0 <= ui < w and 0 <= vi < h):
            return None
        r = cfg.depth_window_px
        win = d[max(0, vi - r): vi + r + 1, max(0, ui - r): ui + r + 1]
        vals = win[np.isfinite(win) & (win > 0.05)]
        if vals.size < 3:
            return None
        z = float(np.percentile(vals, cfg.near_percentile)) + cfg.limb_radius_m
        return self._ray_point(frame, u, v, z)

    def _ray_point(self, frame: RGBDFrame, u: float, v: float, z: float) -> F64:
        point: F64 = transform_points(frame.T_base_camera, backproject([u], [v], [z],
                                                                       frame.intrinsics))[0]
        return point

    def process(self, frame: RGBDFrame, kp: Keypoints2D | None) -> SkeletonResult:
        cfg = self.config
        if kp is None:
            self.reset()
            return SkeletonResult(SkeletonStatus.NO_PERSON, None, None, None,
                                  "I do not see anyone")
        joints: dict[str, F64] = {}
        conf: dict[str, float] = {}
        for name, (u, v) in kp.uv.items():
            if kp.visibility.get(name, 0.0) < cfg.min_visibility and "shoulder" not in name:
                continue
            p = self.lift_point(frame, u, v)
            if p is not None:
                joints[name] = p
                conf[name] = kp.visibility.get(name, 0.0)
        joints, conf, kp = self._assign_sides(joints, conf, kp)
        arm = self._pointing_arm(joints, kp)
        e_name, w_name, s_name = f"{arm}_elbow", f"{arm}_wrist", f"{arm}_shoulder"
        if (kp.visibility.get(e_name, 0.0) < cfg.min_visibility
                or kp.visibility.get(w_name, 0.0) < cfg.min_visibility
                or not _inside(frame, kp.uv[e_name]) or not _inside(frame, kp.uv[w_name])):
            skel = Skeleton(frame.t, {k: vec3(p) for k, p in joints.items()}, conf)
            return SkeletonResult(SkeletonStatus.ARM_NOT_VISIBLE, skel, None, kp,
                                  f"I cannot see your {arm} arm")
        if e_name not in joints or w_name not in joints:
            skel = Skeleton(frame.t, {k: vec3(p) for k, p in joints.items()}, conf)
            return SkeletonResult(SkeletonStatus.NO_DEPTH, skel, None, kp,
                                  f"no depth under your {arm} arm")
        elbow, wrist = joints[e_name], self._repair_wrist(frame, kp, joints, e_name, w_name,
                                                          s_name)
        if self._last_t is not None and frame.t - self._last_t > 1.0:
            self.reset()
        self._last_t = frame.t
        elbow = self._smooth("elbow", elbow)
        wrist = self._smooth("wrist", wrist)
        joints[e_name], joints[w_name] = elbow, wrist
        skel = Skeleton(frame.t, {k: vec3(p) for k, p in joints.items()}, conf)
        ray = PointingRay.from_forearm(frame.t, elbow, wrist,
                                       arm=arm if arm in ("left", "right") else "right")
        if ray is None:
            return SkeletonResult(SkeletonStatus.NOT_POINTING, skel, None, kp,
                                  "your forearm is too short to see a direction")
        direction = np.asarray(ray.direction)
        ray = dataclasses.replace(ray, still=self._still(frame.t, direction))
        if not self._points_at_table(elbow, direction):
            return SkeletonResult(SkeletonStatus.NOT_POINTING, skel, ray, kp,
                                  "your arm is not pointing at the table")
        return SkeletonResult(SkeletonStatus.OK, skel, ray, kp)

    # ---------------------------------------------------------------- helpers
    def _assign_sides(self, joints: dict[str, F64], conf: dict[str, float], kp: Keypoints2D
                      ) -> tuple[dict[str, F64], dict[str, float], Keypoints2D]:
        """Swap the model's left and right if the 3D shoulders say so."""
        ls, rs = joints.get("left_shoulder"), joints.get("right_shoulder")
        if ls is None or rs is None:
            return joints, conf, kp
        mid = (ls + rs) / 2.0
        forward = np.asarray(self.config.facing_point, dtype=np.float64) - mid
        forward[2] = 0.0
        right = np.cross(_unit(forward), [0.0, 0.0, 1.0])
        if float((rs - ls) @ right) >= 0.0:
            return joints, conf, kp

        def swap(name: str) -> str:
            if name.startswith("left_"):
                return "right_" + name[5:]
            if name.startswith("right_"):
                return "left_" + name[6:]
            return name

        return ({swap(k): v for k, v in joints.items()}, {swap(k): v for k, v in conf.items()},
                Keypoints2D({swap(k): v for k, v in kp.uv.items()},
                            {swap(k): v for k, v in kp.visibility.items()}))

    def _pointing_arm(self, joints: dict[str, F64], kp: Keypoints2D) -> str:
        if self.config.arm in ("left", "right"):
            return self.config.arm
        lw, rw = joints.get("left_wrist"), joints.get("right_wrist")
        if lw is None:
            return "right"
        if rw is None:
            return "left"
        return "left" if lw[2] > rw[2] else "right"

    def _repair_wrist(self, frame: RGBDFrame, kp: Keypoints2D, joints: dict[str, F64],
                      e_name: str, w_name: str, s_name: str) -> F64:
        """Keep the forearm its known length when the wrist's depth disagrees."""
        cfg = self.config
        elbow, wrist = joints[e_name], joints[w_name]
        length = float(np.linalg.norm(wrist - elbow))
        L = self._forearm_m
        if abs(length - L) <= cfg.length_tolerance * L:
            if kp.visibility.get(w_name, 0.0) > 0.7 and kp.visibility.get(e_name, 0.0) > 0.7:
                self._forearm_m = 0.95 * self._forearm_m + 0.05 * length
            return wrist
        # solve |c + s*ray - elbow| = L for the wrist on its pixel ray (c: camera centre)
        u, v = kp.uv[w_name]
        c = frame.T_base_camera[:3, 3]
        p1 = self._ray_point(frame, u, v, 1.0)
        ray = _unit(p1 - c)
        oc = c - elbow
        b = float(ray @ oc)
        disc = b * b - (float(oc @ oc) - L * L)
        if disc < 0.0:
            s = -b  # closest point of the ray to the elbow
        else:
            roots = (-b - math.sqrt(disc), -b + math.sqrt(disc))
            measured = float(np.linalg.norm(wrist - c))
            s = min(roots, key=lambda r: abs(r - measured))
        return np.asarray(c + s * ray, dtype=np.float64)

    def _still(self, t: float, direction: F64) -> bool:
        cfg = self.config
        self._history.append((t, direction))
        while self._history and self._history[0][0] < t - cfg.still_window_s:
            self._history.popleft()
        if len(self._history) < 3 or t - self._history[0][0] < 0.6 * cfg.still_window_s:
            return False
        cos_cone = math.cos(math.radians(cfg.still_cone_deg))
        return all(float(d @ direction) >= cos_cone for _, d in self._history)

    def _points_at_table(self, origin: F64, direction: F64) -> bool:
        cfg = self.config
        if direction[2] >= -1e-3:
            return False
        s = (cfg.table_z - origin[2]) / direction[2]
        hit = origin + s * direction
        return bool(s > 0 and math.hypot(hit[0], hit[1]) < cfg.max_reach_m)


def _inside(frame: RGBDFrame, uv: Sequence[float]) -> bool:
    return 0 <= uv[0] < frame.intrinsics.width and 0 <= uv[1] < frame.intrinsics.height
