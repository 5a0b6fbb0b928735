"""Typed, immutable messages passed between the pipeline's stages.

Frames: every 3D quantity is in the robot base frame (= the simulation world frame)
unless its name says otherwise (``T_base_camera`` maps camera points into the base frame).
Units are SI: metres, radians, seconds. Degrees appear only at the user's edge.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

Vec3 = tuple[float, float, float]
Floats = Sequence[float] | npt.NDArray[np.floating[Any]]  # a vector, as a list or an array
ParamValue = float | int | str | bool | None | tuple[float, ...]


def vec3(values: Any) -> Vec3:
    """Coerce any 3-sequence to a tuple of three floats (raises ValueError otherwise)."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _readonly(array: npt.ArrayLike, dtype: npt.DTypeLike | None = None) -> npt.NDArray[Any]:
    out = np.array(array, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------- sensors


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the colour stream (depth is aligned to it)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One aligned colour + depth frame.

    colour: (H, W, 3) uint8 RGB. depth_m: (H, W) float32 metres, 0 where invalid.
    T_base_camera: (4, 4) maps points in the camera optical frame (x right, y down,
    z forward) into the robot base frame.
    """

    colour: npt.NDArray[np.uint8]
    depth_m: npt.NDArray[np.float32]
    intrinsics: CameraIntrinsics
    T_base_camera: npt.NDArray[np.float64]
    t: float

    def __post_init__(self) -> None:
        colour = _readonly(self.colour, np.uint8)
        depth = _readonly(self.depth_m, np.float32)
        transform = _readonly(self.T_base_camera, np.float64)
        h, w = self.intrinsics.height, self.intrinsics.width
        if colour.shape != (h, w, 3):
            raise ValueError(f"colour must be ({h}, {w}, 3), got {colour.shape}")
        if depth.shape != (h, w):
            raise ValueError(f"depth_m must be ({h}, {w}), got {depth.shape}")
        if transform.shape != (4, 4):
            raise ValueError(f"T_base_camera must be (4, 4), got {transform.shape}")
        object.__setattr__(self, "colour", colour)
        object.__setattr__(self, "depth_m", depth)
        object.__setattr__(self, "T_base_camera", transform)


@dataclass(frozen=True)
class AudioChunk:
    """Mono PCM samples (float32 in [-1, 1]) starting at session time t."""

    samples: tuple[float, ...] | npt.NDArray[np.float32]
    sample_rate_hz: int
    t: float


# --------------------------------------------------------------------------- speech


@dataclass(frozen=True)
class Word:
    """One recognised word on the session clock.

    text is what fusion reads (after vocabulary repair); raw keeps what the recogniser
    heard, so nothing is lost.
    """

    text: str
    t_start: float
    t_end: float
    confidence: float = 1.0
    raw: str | None = None

    def __post_init__(self) -> None:
        if self.t_end < self.t_start:
            raise ValueError(f"word {self.text!r}: t_end {self.t_end} < t_start {self.t_start}")


# --------------------------------------------------------------------------- perception


@dataclass(frozen=True)
class SceneObject:
    """An object on the table, as perception (or the simulator's truth) sees it.

    position: centre of its bounding box in the base frame (metres), the paper's xi.
    height_m and width_m are the paper's h (for a collision-free approach) and b (for the
    gripper opening). is_container: things can be put or poured into it.
    """

    id: str
    cls: str
    colour: str
    position: Vec3
    height_m: float
    width_m: float
    is_container: bool = False

    @property
    def top_z(self) -> float:
        return self.position[2] + self.height_m / 2.0

    @property
    def bottom_z(self) -> float:
        return self.position[2] - self.height_m / 2.0


# a forearm seen shorter than this (elbow to wrist) gives no direction to trust
MIN_FOREARM_M = 0.05


@dataclass(frozen=True)
class PointingRay:
    """A pointing ray r: origin r1 (elbow) and unit direction towards r2 (wrist), base frame."""

    t: float
    origin: Vec3
    direction: Vec3
    still: bool = False
    arm: str = "right"

    def __post_init__(self) -> None:
        x, y, z = vec3(self.direction)  # plain floats: rays arrive at 30 Hz per camera
        n = math.sqrt(x * x + y * y + z * z)
        if not math.isfinite(n) or n < 1e-9:
            raise ValueError("pointing ray direction must be a non-zero finite vector")
        object.__setattr__(self, "direction", (x / n, y / n, z / n))
        object.__setattr__(self, "origin", vec3(self.origin))

    @classmethod
    def from_forearm(cls, t: float, elbow: npt.ArrayLike, wrist: npt.ArrayLike, *,
                     arm: str = "right", still: bool = False) -> PointingRay | None:
        """The ray from the elbow through the wrist, or None where it says no direction:
        joints lifted from invalid depth, or a forearm shorter than MIN_FOREARM_M (seen end
        on, or two joints on one pixel). The one place a ray is made from an arm: the pose
        lifter, fusion's skeleton input and the simulated person."""
        e = np.asarray(elbow, dtype=np.float64)
        w = np.asarray(wrist, dtype=np.float64)
        if e.shape != (3,) or w.shape != (3,) or not (np.all(np.isfinite(e))
                                                      and np.all(np.isfinite(w))):
            return None
        if float(np.linalg.norm(w - e)) < MIN_FOREARM_M:
            return None
        return cls(t=t, origin=vec3(e), direction=vec3(w - e), still=still, arm=arm)


@dataclass(frozen=True)
class Skeleton:
    """Body keypoints in the base frame (metres) with per-joint confidence in [0, 1]."""

    t: float
    joints: dict[str, Vec3] = field(default_factory=dict)
    confidence: dict[str, float] = field(default_factory=dict)


# --------------------------------------------------------------------------- fusion


class FusionStatus(enum.StrEnum):
    COMPLETE = "complete"  # omega reached, every sub-command has what it needs
    CLARIFY = "clarify"  # the user must say or show more (ambiguity, missing object)
    CANCELLED = "cancelled"  # the user said "cancel"
    REJECTED = "rejected"  # nothing executable can come of it (unknown action...)
    INCOMPLETE = "incomplete"  # still listening


@dataclass(frozen=True)
class Candidate:
    object_id: str
    distance_m: float


@dataclass(frozen=True)
class SubCommand:
    """C_k: an action, the spoken class, the object chosen at the pronoun, metrics."""

    action: str
    cls: str | None = None
    colour: str | None = None
    object_id: str | None = None
    pronoun: str | None = None
    pronoun_t: float | None = None
    metrics: tuple[tuple[str, ParamValue], ...] = ()
    candidates: tuple[Candidate, ...] = ()
    words: tuple[str, ...] = ()

    def metric(self, name: str, default: ParamValue = None) -> ParamValue:
        for key, value in self.metrics:
            if key == name:
                return value
        return default


@dataclass(frozen=True)
class PointedAt:
    """What the pointing chose at one pronoun, whether or not a sub-command took it."""

    word: str
    t: float
    object_id: str


@dataclass(frozen=True)
class CommandSequence:
    """C = {C1, C2, ..., omega}. pointed: the object pointed at for every pronoun heard
    (a planner that repairs speech may use pronouns fusion could not attach)."""

    subcommands: tuple[SubCommand, ...]
    status: FusionStatus
    reason: str = ""
    closed_by: str | None = None  # "finish", "pause", "cancel", "end" ...
    transcript: tuple[Word, ...] = ()
    ignored_words: tuple[str, ...] = ()
    pointed: tuple[PointedAt, ...] = ()
    # action words the understanding stage took by their sound alone ("tout" as "tidy"),
    # each as the word it was taken for: the program is read back before it runs
    guessed: tuple[Word, ...] = ()


# --------------------------------------------------------------------------- planning


@dataclass(frozen=True)
class IntentStep:
    action: str
    object_id: str | None
    params: tuple[tuple[str, ParamValue], ...] = ()

    def param(self, name: str, default: ParamValue = None) -> ParamValue:
        for key, value in self.params:
            if key == name:
                return value
        return default


@dataclass(frozen=True)
class Intention:
    """I = F(I_A1, I_O1, I_A2, I_O2, ..., omega): what the user wants, resolved to ids."""

    steps: tuple[IntentStep, ...]
    summary: str


@dataclass(frozen=True)
class SkillCall:
    """One typed call of a robot skill. args values are plain JSON-able values."""

    skill: str
    args: tuple[tuple[str, ParamValue], ...] = ()

    def arg(self, name: str, default: ParamValue = None) -> ParamValue:
        for key, value in self.args:
            if key == name:
                return value
        return default

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"skill": self.skill}
        for key, value in self.args:
            out[key] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True)
class ActionProgram:
    """A candidate program: unverified, so nothing executes it."""

    steps: tuple[SkillCall, ...]
    source: str = "rules"  # which planner made it


# --------------------------------------------------------------------------- verify


class Verdict(enum.StrEnum):
    OK = "ok"
    CLARIFY = "clarify"
    REJECTED = "rejected"


@dataclass(frozen=True)
class CheckResult:
    check: str
    passed: bool
    reason: str = ""
    step_index: int | None = None
    severity: Verdict = Verdict.REJECTED  # what a failure means


@dataclass(frozen=True)
class VerificationReport:
    verdict: Verdict
    reason: str
    results: tuple[CheckResult, ...] = ()

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)


# --------------------------------------------------------------------------- execute


class ExecutionStatus(enum.StrEnum):
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    STOPPED = "stopped"  # user stop or fault: the robot is stopped, program aborted


@dataclass(frozen=True)
class StepOutcome:
    index: int
    skill: str
    ok: bool
    message: str = ""
    duration_s: float = 0.0


@dataclass(frozen=True)
class ExecutionResult:
    status: ExecutionStatus
    steps: tuple[StepOutcome, ...]
    message: str = ""


# --------------------------------------------------------------------------- world


@dataclass(frozen=True)
class SceneState:
    """What planning and verification know of the world: the objects and what is held."""

    objects: tuple[SceneObject, ...]
    holding: str | None = None

    def get(self, object_id: str) -> SceneObject | None:
        return next((o for o in self.objects if o.id == object_id), None)

    def first_of_class(self, cls: str) -> SceneObject | None:
        return next((o for o in self.objects if o.cls == cls), None)

    @property
    def ids(self) -> frozenset[str]:
        return frozenset(o.id for o in self.objects)
