"""The simulated user: a seated person whose right forearm points over a time course.

A gesture raises the arm (smoothstep over ``raise_s``), holds it for ``duration`` and
lowers it again. While pointing, the elbow -> wrist ray passes through the target (plus
an optional systematic offset and Gaussian noise, since real people point inaccurately:
see FACTS.md). The ground-truth skeleton and pointing ray are available at any time t.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import PointingRay, Skeleton, vec3
from nmm_hri.sim.scene import HumanSpec

Vec = npt.NDArray[np.float64]

# rest pose: upper arm hanging, forearm towards the lap (the ray points into the floor)
_REST_UPPER = np.array([-0.12, 0.0, -1.0])
_REST_FORE = np.array([-0.55, -0.15, -0.82])


def _unit(v: npt.ArrayLike) -> Vec:
    a = np.asarray(v, dtype=float)
    return a / float(np.linalg.norm(a))


def _smoothstep(x: float) -> float:
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class Gesture:
    target: tuple[float, float, float]
    t_start: float
    duration: float
    raise_s: float
    lower_s: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def t_hold(self) -> float:
        return self.t_start + self.raise_s

    @property
    def t_end(self) -> float:
        return self.t_start + self.raise_s + self.duration + self.lower_s

    def phase(self, t: float) -> float:
        """0 at rest, 1 while fully pointing."""
        if t <= self.t_start or t >= self.t_end:
            return 0.0
        if t < self.t_hold:
            return _smoothstep((t - self.t_start) / max(self.raise_s, 1e-6))
        if t <= self.t_hold + self.duration:
            return 1.0
        return 1.0 - _smoothstep((t - self.t_hold - self.duration) / max(self.lower_s, 1e-6))


class SimHuman:
    """Scripted pointing and ground-truth body keypoints (base frame, metres)."""

    def __init__(self, spec: HumanSpec, seed: int = 0) -> None:
        self.spec = spec
        self.gestures: list[Gesture] = []
        self._rng = np.random.default_rng(seed)
        s = spec
        self.right_shoulder = np.array([s.x, s.y + s.shoulder_half_width, s.shoulder_z])
        self.left_shoulder = np.array([s.x, s.y - s.shoulder_half_width, s.shoulder_z])
        self.head = np.array([s.x, s.y, s.shoulder_z + 0.21])

    # ------------------------------------------------------------------ scripting

    def point_at(
        self,
        target_xyz: Sequence[float],
        t_start: float,
        duration: float = 1.5,
        *,
        raise_s: float = 0.6,
        lower_s: float = 0.6,
        offset_m: Sequence[float] = (0.0, 0.0, 0.0),
        noise_m: float = 0.0,
    ) -> Gesture:
        """Point the right forearm at target_xyz: start raising at t_start (session seconds),
        hold fully for `duration` s, then lower. offset_m is a systematic aiming error,
        noise_m the standard deviation of a per-gesture random one (metres, at the target)."""
        off = np.asarray(offset_m, dtype=float)
        if noise_m > 0.0:
            off = off + self._rng.normal(0.0, noise_m, 3) * np.array([1.0, 1.0, 0.3])
        g = Gesture(vec3(target_xyz), float(t_start), float(duration), float(raise_s),
                    float(lower_s), vec3(off))
        self.gestures.append(g)
        self.gestures.sort(key=lambda x: x.t_start)
        return g

    def clear(self) -> None:
        self.gestures.clear()

    def active_gesture(self, t: float) -> tuple[Gesture | None, float]:
        best: tuple[Gesture | None, float] = (None, 0.0)
        for g in self.gestures:
            ph = g.phase(t)
            if ph > best[1]:
                best = (g, ph)
        return best

    # ------------------------------------------------------------------ kinematics

    def arm_directions(self, t: float) -> tuple[Vec, Vec]:
        """Unit directions of the right upper arm and forearm at time t."""
        g, ph = self.active_gesture(t)
        if g is None or ph <= 0.0:
            return _unit(_REST_UPPER), _unit(_REST_FORE)
        target = np.asarray(g.target) + np.asarray(g.offset)
        u_point, f_point = self._pointing_directions(target)
        upper = _unit((1 - ph) * _unit(_REST_UPPER) + ph * u_point)
        fore = _unit((1 - ph) * _unit(_REST_FORE) + ph * f_point)
        if ph >= 1.0:
            return u_point, f_point
        return upper, fore

    def _pointing_directions(self, target: Vec) -> tuple[Vec, Vec]:
        s = self.spec
        to_target = _unit(target - self.right_shoulder)
        upper = _unit(to_target + np.array([0.0, 0.0, -0.45]))  # elbow a little low
        elbow = self.right_shoulder + s.upper_arm_m * upper
        fore = _unit(target - elbow)  # the forearm ray goes exactly through the target
        return upper, fore

    def joints(self, t: float) -> dict[str, Vec]:
        s = self.spec
        upper, fore = self.arm_directions(t)
        elbow = self.right_shoulder + s.upper_arm_m * upper
        wrist = elbow + s.forearm_m * fore
        index = wrist + (s.hand_m + 0.03) * fore
        l_elbow = self.left_shoulder + np.array([-0.05, -0.02, -s.upper_arm_m])
        l_wrist = l_elbow + np.array([-0.23, 0.06, 0.03])
        head = self.head
        face_x = head[0] - 0.085
        return {
            "nose": np.array([face_x - 0.02, head[1], head[2] - 0.005]),
            "right_eye": np.array([face_x - 0.004, head[1] + 0.032, head[2] + 0.02]),
            "left_eye": np.array([face_x - 0.004, head[1] - 0.032, head[2] + 0.02]),
            "right_ear": np.array([head[0], head[1] + 0.08, head[2]]),
            "left_ear": np.array([head[0], head[1] - 0.08, head[2]]),
            "mouth": np.array([face_x + 0.007, head[1], head[2] - 0.045]),
            "right_shoulder": self.right_shoulder.copy(),
            "left_shoulder": self.left_shoulder.copy(),
            "right_elbow": elbow,
            "left_elbow": l_elbow,
            "right_wrist": wrist,
            "left_wrist": l_wrist,
            "right_index": index,
            "right_hip": np.array([s.x, s.y + 0.12, s.shoulder_z - 0.5]),
            "left_hip": np.array([s.x, s.y - 0.12, s.shoulder_z - 0.5]),
        }

    def skeleton(self, t: float) -> Skeleton:
        """Ground-truth keypoints at session time t (confidence 1)."""
        j = self.joints(t)
        return Skeleton(t=t, joints={k: vec3(v) for k, v in j.items()},
                        confidence=dict.fromkeys(j, 1.0))

    def pointing_ray(self, t: float) -> PointingRay:
        """The true right-forearm ray (elbow -> wrist); still=True while fully pointing."""
        j = self.joints(t)
        _, ph = self.active_gesture(t)
        ray = PointingRay.from_forearm(t, j["right_elbow"], j["right_wrist"], still=ph >= 1.0)
        assert ray is not None  # the simulated forearm is always its full length
        return ray

    def mocap_poses(self, t: float) -> tuple[Vec, Vec, Vec, Vec]:
        """Positions and quaternions (w, x, y, z) of the upper-arm and forearm bodies,
        whose local z axis runs along the segment."""
        s = self.spec
        upper, fore = self.arm_directions(t)
        elbow = self.right_shoulder + s.upper_arm_m * upper
        return self.right_shoulder, _quat_z_to(upper), elbow, _quat_z_to(fore)


def _quat_z_to(d: Vec) -> Vec:
    """Quaternion rotating +z onto unit vector d."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -0.999999:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    w = 1.0 + c
    q = np.array([w, axis[0], axis[1], axis[2]])
    return q / float(np.linalg.norm(q))


def ray_distance_to_point(ray: PointingRay, p: Sequence[float]) -> float:
    """Perpendicular distance from p to the ray's line (the paper's Eq. 1)."""
    o = np.asarray(ray.origin)
    d = np.asarray(ray.direction)
    v = np.asarray(p, dtype=float) - o
    return float(np.linalg.norm(np.cross(d, v)))


__all__ = ["Gesture", "SimHuman", "ray_distance_to_point"]
