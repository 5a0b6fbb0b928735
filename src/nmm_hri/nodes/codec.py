"""Message encodings on the wire.

Two encodings, told apart by their first bytes:

- JSON (Zenoh encoding ``application/json``): a UTF-8 object ``{"type": ..., "data": ...}``
  for every message without arrays (words, rays, skeletons, scenes, outcomes, results,
  control and health messages).
- NMM buffers (encoding ``application/octet-stream;nmm1``): ``b"NMM1"``, a little-endian
  uint32 header length, the JSON header ``{"type", "data", "buffers": [{"name", "dtype",
  "shape", "offset", "nbytes"}]}``, then the raw C-order array bytes (offsets are from the
  end of the header). Used for RGB-D frames (uint8 colour, float32 depth) and audio.

Decoding returns the pipeline's own frozen messages (``nmm_hri.messages``); dicts for the
rest. The execution stage never trusts a program from the wire: it re-verifies it.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.errors import NmmHriError
from nmm_hri.messages import (
    AudioChunk,
    CameraIntrinsics,
    ExecutionResult,
    ExecutionStatus,
    PointingRay,
    RGBDFrame,
    SceneObject,
    SceneState,
    Skeleton,
    StepOutcome,
    Word,
    vec3,
)

MAGIC = b"NMM1"
JSON_ENCODING = "application/json"
BUFFER_ENCODING = "application/octet-stream;nmm1"


class CodecError(NmmHriError):
    """A payload is not a message this version understands."""


# --------------------------------------------------------------------------- to dicts


def scene_to_dict(scene: SceneState) -> dict[str, Any]:
    return {"holding": scene.holding, "objects": [
        {"id": o.id, "class": o.cls, "colour": o.colour, "position": list(o.position),
         "height": o.height_m, "width": o.width_m, "container": o.is_container}
        for o in scene.objects]}


def scene_from_dict(d: dict[str, Any]) -> SceneState:
    return SceneState(tuple(
        SceneObject(o["id"], o["class"], o["colour"], vec3(o["position"]), float(o["height"]),
                    float(o["width"]), bool(o["container"])) for o in d["objects"]),
        holding=d.get("holding"))


def result_to_dict(r: ExecutionResult) -> dict[str, Any]:
    return {"status": r.status.value, "message": r.message, "steps": [
        {"index": s.index, "skill": s.skill, "ok": s.ok, "message": s.message,
         "duration_s": s.duration_s} for s in r.steps]}


def result_from_dict(d: dict[str, Any]) -> ExecutionResult:
    return ExecutionResult(ExecutionStatus(d["status"]), tuple(
        StepOutcome(s["index"], s["skill"], s["ok"], s["message"], s["duration_s"])
        for s in d["steps"]), d["message"])


def _json_of(msg: Any) -> tuple[str, Any]:
    if isinstance(msg, Word):
        return "Word", {"text": msg.text, "t_start": msg.t_start, "t_end": msg.t_end,
                        "confidence": msg.confidence, "raw": msg.raw}
    if isinstance(msg, PointingRay):
        return "PointingRay", {"t": msg.t, "origin": list(msg.origin),
                               "direction": list(msg.direction), "still": msg.still,
                               "arm": msg.arm}
    if isinstance(msg, Skeleton):
        return "Skeleton", {"t": msg.t, "joints": {k: list(v) for k, v in msg.joints.items()},
                            "confidence": dict(msg.confidence)}
    if isinstance(msg, SceneState):
        return "SceneState", scene_to_dict(msg)
    if isinstance(msg, ExecutionResult):
        return "ExecutionResult", result_to_dict(msg)
    if isinstance(msg, dict):
        return str(msg.get("type", "dict")), msg
    raise CodecError(f"no wire encoding for {type(msg).__name__}")


def _from_json(kind: str, d: Any) -> Any:
    if kind == "Word":
        return Word(d["text"], d["t_start"], d["t_end"], d["confidence"], d["raw"])
    if kind == "PointingRay":
        return PointingRay(d["t"], vec3(d["origin"]), vec3(d["direction"]), d["still"], d["arm"])
    if kind == "Skeleton":
        return Skeleton(d["t"], {k: vec3(v) for k, v in d["joints"].items()},
                        dict(d["confidence"]))
    if kind == "SceneState":
        return scene_from_dict(d)
    if kind == "ExecutionResult":
        return result_from_dict(d)
    return d


# --------------------------------------------------------------------------- encode


def encode(msg: Any) -> tuple[bytes, str]:
    """A message to (payload, Zenoh encoding string)."""
    if isinstance(msg, RGBDFrame):
        i = msg.intrinsics
        data = {"t": msg.t, "intrinsics": {"width": i.width, "height": i.height, "fx": i.fx,
                                           "fy": i.fy, "cx": i.cx, "cy": i.cy}}
        return _pack("RGBDFrame", data, {"colour": msg.colour, "depth_m": msg.depth_m,
                                         "T_base_camera": msg.T_base_camera}), BUFFER_ENCODING
    if isinstance(msg, AudioChunk):
        samples = np.asarray(msg.samples, dtype=np.float32)
        return _pack("AudioChunk", {"t": msg.t, "sample_rate_hz": msg.sample_rate_hz},
                     {"samples": samples}), BUFFER_ENCODING
    kind, data = _json_of(msg)
    return json.dumps({"type": kind, "data": data}, separators=(",", ":")).encode(), \
        JSON_ENCODING


def _pack(kind: str, data: dict[str, Any], arrays: dict[str, npt.NDArray[Any]]) -> bytes:
    buffers, blobs, offset = [], [], 0
    for name, arr in arrays.items():
        a = np.ascontiguousarray(arr)
        blobs.append(a.tobytes())
        buffers.append({"name": name, "dtype": a.dtype.str, "shape": list(a.shape),
                        "offset": offset, "nbytes": a.nbytes})
        offset += a.nbytes
    header = json.dumps({"type": kind, "data": data, "buffers": buffers},
                        separators=(",", ":")).encode()
    return b"".join([MAGIC, struct.pack("<I", len(header)), header, *blobs])


# --------------------------------------------------------------------------- decode


def decode(payload: bytes | bytearray | memoryview) -> Any:
    """A payload back to a message (RGBDFrame, Word, ... or a dict for control messages)."""
    buf = memoryview(payload)
    if bytes(buf[:4]) == MAGIC:
        (n,) = struct.unpack("<I", buf[4:8])
        header = json.loads(bytes(buf[8:8 + n]))
        base = 8 + n
        arrays = {}
        for b in header["buffers"]:
            start = base + b["offset"]
            arrays[b["name"]] = np.frombuffer(buf[start:start + b["nbytes"]],
                                              dtype=np.dtype(b["dtype"])).reshape(b["shape"])
        d = header["data"]
        if header["type"] == "RGBDFrame":
            return RGBDFrame(arrays["colour"], arrays["depth_m"],
                             CameraIntrinsics(**d["intrinsics"]), arrays["T_base_camera"], d["t"])
        if header["type"] == "AudioChunk":
            return AudioChunk(arrays["samples"], d["sample_rate_hz"], d["t"])
        raise CodecError(f"unknown buffer message type {header['type']!r}")
    try:
        obj = json.loads(bytes(buf))
        return _from_json(obj["type"], obj["data"])
    except (ValueError, KeyError, TypeError) as exc:
        raise CodecError(f"not an NMM-HRI message: {exc}") from None
