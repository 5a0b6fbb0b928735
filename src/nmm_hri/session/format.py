"""The session file format (version 1): a recorded command, replayable through the pipeline.

Documented in docs/session-format.md; docs/session.schema.json is generated from these
models (`nmm-hri schema`), and a test keeps the two in step.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from nmm_hri.errors import SessionFormatError
from nmm_hri.messages import PointingRay, SceneObject, SceneState, Skeleton, Word, vec3

FORMAT_NAME = "nmm-hri-session"
FORMAT_VERSION = 1


# Bounds of what a session can hold: a table-top scene, a recording of at most a day
MAX_COORD_M = 100.0
MAX_TIME_S = 86_400.0


class _Strict(BaseModel):
    # strict: "0.3", true or "yes" are not numbers; no infinities or NaN anywhere
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def _finite3(v: list[float]) -> list[float]:
    if len(v) != 3:
        raise ValueError(f"expected 3 numbers [x, y, z], got {len(v)}")
    if any(x != x or x in (float("inf"), float("-inf")) for x in v):
        raise ValueError("coordinates must be finite numbers")
    if any(abs(x) > MAX_COORD_M for x in v):
        raise ValueError(f"coordinates must be within {MAX_COORD_M:.0f} m of the robot base")
    return v


def _printable_id(v: str) -> str:
    if not v.isprintable() or v != v.strip():
        raise ValueError("an id is printable characters with no surrounding spaces "
                         "(no newlines, no control characters)")
    return v




class ObjectModel(_Strict):
    id: str = Field(min_length=1, max_length=64)
    cls: str = Field(alias="class", min_length=1, max_length=32)
    colour: str = Field(default="", max_length=32)
    position: list[float] = Field(description="bounding-box centre, robot base frame, metres")
    height: float = Field(gt=0, lt=2.0, description="metres")
    width: float = Field(gt=0, lt=2.0, description="metres")
    container: bool = False

    _v_pos = field_validator("position")(_finite3)
    _v_id = field_validator("id")(_printable_id)


class WordModel(_Strict):
    text: str = Field(max_length=200)
    t_start: float = Field(ge=0, le=MAX_TIME_S)
    t_end: float = Field(ge=0, le=MAX_TIME_S)
    confidence: float = Field(default=1.0, ge=0, le=1)
    raw: str | None = None


class RayModel(_Strict):
    t: float = Field(ge=0, le=MAX_TIME_S)
    origin: list[float] = Field(description="elbow r1, base frame, metres")
    direction: list[float] = Field(description="towards the wrist r2; need not be unit")
    still: bool = False
    arm: Literal["left", "right"] = "right"

    _v_origin = field_validator("origin")(_finite3)

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, v: list[float]) -> list[float]:
        _finite3(v)
        squared = sum(x * x for x in v)  # overflows to inf for |x| > 1e154, as in PointingRay
        if not math.isfinite(squared) or squared < 1e-12:
            raise ValueError("direction must be a non-zero vector of finite length")
        return v


class SkeletonModel(_Strict):
    t: float = Field(ge=0, le=MAX_TIME_S)
    joints: dict[str, list[float]]
    confidence: dict[str, float] = Field(default_factory=dict)

    @field_validator("joints")
    @classmethod
    def _joints3(cls, v: dict[str, list[float]]) -> dict[str, list[float]]:
        for p in v.values():
            _finite3(p)
        return v


class TapModel(_Strict):
    """A deictic selection made by tapping an object on the camera view (no arm needed)."""

    t: float = Field(ge=0, le=MAX_TIME_S)
    object: str = Field(min_length=1, max_length=64)

    _v_id = field_validator("object")(_printable_id)


class IntrinsicsModel(_Strict):
    width: int = Field(gt=0, le=8192, description="pixels")
    height: int = Field(gt=0, le=8192, description="pixels")
    fx: float = Field(gt=0, description="focal length, pixels")
    fy: float = Field(gt=0, description="focal length, pixels")
    cx: float = Field(description="principal point, pixels")
    cy: float = Field(description="principal point, pixels")


class FrameModel(_Strict):
    """One recorded RGB-D frame (depth aligned to colour), for replay through perception."""

    t: float = Field(ge=0, le=MAX_TIME_S, description="seconds, the session's clock")
    colour_jpeg: str = Field(description="RGB colour image: a JPEG file, base64")
    depth_png_mm: str = Field(
        description="depth aligned to colour: a 16-bit single-channel PNG in millimetres "
                    "(0 = no depth), base64")
    intrinsics: IntrinsicsModel
    T_base_camera: list[list[float]] = Field(
        description="4x4, rows: camera optical frame (x right, y down, z forward) -> base")
    robot_q: list[float] | None = Field(
        default=None, description="the arm's 6 joint angles (rad) then, to filter it out")

    @field_validator("T_base_camera")
    @classmethod
    def _mat4(cls, v: list[list[float]]) -> list[list[float]]:
        if len(v) != 4 or any(len(row) != 4 for row in v):
            raise ValueError("T_base_camera must be 4 rows of 4 numbers")
        return v

    @field_validator("robot_q")
    @classmethod
    def _six(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and len(v) != 6:
            raise ValueError(f"robot_q must have 6 joint angles, got {len(v)}")
        return v


class RobotModel(_Strict):
    holding: str | None = None


class ExpectModel(_Strict):
    """What the session should produce (used by tests and the example files)."""

    verdict: Literal["ok", "clarify", "rejected"]
    program: list[dict[str, Any]] | None = None
    objects: list[str | None] | None = None


class SessionModel(_Strict):
    format: Literal["nmm-hri-session"] = "nmm-hri-session"
    version: Literal[1] = 1
    description: str = ""
    scene: list[ObjectModel] = Field(max_length=200)
    robot: RobotModel = RobotModel()
    words: list[WordModel] = Field(max_length=5000)
    rays: list[RayModel] = Field(default_factory=list, max_length=200_000)
    skeletons: list[SkeletonModel] = Field(default_factory=list, max_length=200_000)
    taps: list[TapModel] = Field(default_factory=list, max_length=1000)
    frames: list[FrameModel] = Field(default_factory=list, max_length=100_000)
    expect: ExpectModel | None = None


class Session:
    """A validated session converted to pipeline messages."""

    def __init__(self, model: SessionModel) -> None:
        self.model = model
        ids = [o.id for o in model.scene]
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            raise SessionFormatError(f"scene: object ids must be unique, repeated: {dupes}")
        if model.robot.holding is not None and model.robot.holding not in ids:
            raise SessionFormatError(
                f"robot.holding: {model.robot.holding!r} is not an object in scene"
            )
        for i, w in enumerate(model.words):
            if w.t_end < w.t_start:
                raise SessionFormatError(f"words[{i}].t_end: ends before it starts")
        self.scene = SceneState(
            objects=tuple(
                SceneObject(o.id, o.cls, o.colour, vec3(o.position), o.height, o.width,
                            o.container)
                for o in model.scene
            ),
            holding=model.robot.holding,
        )
        self.words = tuple(
            Word(w.text, w.t_start, w.t_end, w.confidence, w.raw) for w in model.words
        )
        self.rays = tuple(
            PointingRay(r.t, vec3(r.origin), vec3(r.direction), r.still, r.arm)
            for r in model.rays
        )
        self.skeletons = tuple(
            Skeleton(s.t, {k: vec3(v) for k, v in s.joints.items()}, dict(s.confidence))
            for s in model.skeletons
        )
        self.taps = tuple((tap.t, tap.object) for tap in model.taps)
        self.expect = model.expect
        self._frames: tuple[Any, ...] | None = None

    @property
    def frames(self) -> tuple[Any, ...]:
        """The recorded RGB-D frames, decoded on first use: a tuple of
        ``nmm_hri.perception.recording.RecordedFrame`` (frame, robot_q)."""
        if self._frames is None:
            from nmm_hri.perception.errors import PerceptionError
            from nmm_hri.perception.recording import decode_frame

            out = []
            for i, f in enumerate(self.model.frames):
                try:
                    out.append(decode_frame(f))
                except PerceptionError as exc:
                    raise SessionFormatError(f"frames[{i}]: {exc}") from None
            self._frames = tuple(out)
        return self._frames


def _location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def parse_session(data: Any) -> Session:
    try:
        model = SessionModel.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        more = f" (and {exc.error_count() - 1} more problems)" if exc.error_count() > 1 else ""
        raise SessionFormatError(f"{_location(err['loc'])}: {err['msg']}{more}") from None
    return Session(model)


def load_session(path: str | Path) -> Session:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SessionFormatError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise SessionFormatError(f"{path} is not UTF-8 text (byte {exc.start})") from None
    return loads_session(text, str(path))


def loads_session(text: str, source: str = "<stdin>") -> Session:
    """A session from its JSON text; source names it in the errors."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SessionFormatError(
            f"{source} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
        ) from None
    except RecursionError:
        raise SessionFormatError(f"{source} nests JSON too deeply to be a session") from None
    return parse_session(data)


def json_schema() -> dict[str, Any]:
    schema = SessionModel.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "NMM-HRI session, version 1"
    return schema
