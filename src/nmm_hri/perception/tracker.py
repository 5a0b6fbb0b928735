"""Stable object ids across frames.

Detections are matched to tracks by nearest position (greedy, closest pair first) within
``gate_m``, preferring the same class and colour. A track that is not seen survives
``max_missed`` frames (an occluded object keeps its id); the object the robot holds is
carried with the gripper and never expires, so when it is put down it keeps its id.
Ids read like "cup_red_1": class, colour, then a counter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from nmm_hri.messages import SceneObject, vec3


@dataclass(frozen=True)
class TrackerConfig:
    gate_m: float = 0.08  # a detection farther than this from a track starts a new one
    class_mismatch_m: float = 0.03  # matching across classes costs this much extra
    max_missed: int = 15
    min_hits: int = 1  # frames before a new track is reported
    position_alpha: float = 0.6  # smoothing of the reported position (1: none)
    held_gate_m: float = 0.15  # a detection this close to the gripper is the held object


@dataclass
class _Track:
    obj: SceneObject
    hits: int = 1
    missed: int = 0
    held: bool = False
    votes: dict[str, float] = field(default_factory=dict)  # class -> frames seen as it

    def vote(self, cls: str) -> str:
        """Count this frame's class; the track's class is the one seen most often (a
        partly occluded or noisy frame does not turn a cup into a box)."""
        self.votes[cls] = self.votes.get(cls, 0.0) + 1.0
        return max(self.votes.items(), key=lambda kv: kv[1])[0]


class ObjectTracker:
    """update(detections, holding=..., gripper_position=...) -> objects with stable ids."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._tracks: dict[str, _Track] = {}
        self._counter: dict[str, int] = {}

    @property
    def tracks(self) -> tuple[SceneObject, ...]:
        return tuple(t.obj for t in self._tracks.values())

    def reset(self) -> None:
        self._tracks.clear()
        self._counter.clear()

    def _new_id(self, obj: SceneObject) -> str:
        stem = "_".join(x for x in (obj.cls, obj.colour) if x) or "object"
        n = self._counter.get(stem, 0) + 1
        self._counter[stem] = n
        return f"{stem}_{n}"

    def update(self, detections: Sequence[SceneObject], *, holding: str | None = None,
               gripper_position: Sequence[float] | None = None) -> tuple[SceneObject, ...]:
        """Match this frame's detections (their ids are ignored) to the tracks.

        holding: the id of the track the robot holds (from the robot's state), if any;
        gripper_position: the tool centre point in the base frame, to carry it along.
        """
        cfg = self.config
        for tid, tr in self._tracks.items():
            tr.held = tid == holding
        grip = np.asarray(gripper_position, dtype=float) if gripper_position is not None else None
        ids = list(self._tracks)
        pairs: list[tuple[float, int, str]] = []
        for i, det in enumerate(detections):
            p = np.asarray(det.position)
            for tid in ids:
                tr = self._tracks[tid]
                ref = np.asarray(tr.obj.position)
                if tr.held and grip is not None:
                    ref = grip
                gate = cfg.held_gate_m if tr.held else cfg.gate_m
                d = float(np.linalg.norm(p - ref))
                if d > gate:
                    continue
                if det.cls != tr.obj.cls and det.cls not in tr.votes and not tr.held:
                    d += cfg.class_mismatch_m
                if det.colour != tr.obj.colour:
                    d += cfg.class_mismatch_m / 2
                pairs.append((d, i, tid))
        pairs.sort()
        used_det: set[int] = set()
        used_track: set[str] = set()
        for _, i, tid in pairs:
            if i in used_det or tid in used_track:
                continue
            used_det.add(i)
            used_track.add(tid)
            tr = self._tracks[tid]
            det = detections[i]
            a = cfg.position_alpha
            pos = vec3(a * np.asarray(det.position) + (1 - a) * np.asarray(tr.obj.position))
            keep_cls = tr.obj.cls if tr.held else tr.vote(det.cls)
            tr.obj = replace(det, id=tid, cls=keep_cls, position=pos)
            tr.hits += 1
            tr.missed = 0
        for i, det in enumerate(detections):
            if i in used_det:
                continue
            tid = self._new_id(det)
            self._tracks[tid] = _Track(replace(det, id=tid), votes={det.cls: 1.0})
        for tid in list(self._tracks):
            tr = self._tracks[tid]
            if tid in used_track or (tr.hits == 1 and tid not in ids):
                continue
            if tr.held:
                if grip is not None:
                    tr.obj = replace(tr.obj, position=vec3(grip))
                continue
            tr.missed += 1
            if tr.missed > cfg.max_missed:
                del self._tracks[tid]
        # an object unseen for a few frames (occluded by a hand) is still on the table
        return tuple(t.obj for t in self._tracks.values() if t.hits >= cfg.min_hits)
