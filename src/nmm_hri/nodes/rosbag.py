"""Sessions to and from ROS 2 bags (``rosbags``, no ROS install needed; extra ``distributed``).

Topics written (all stamped on the session clock, ``t0_ns`` + t):

- ``/nmm/scene``       std_msgs/msg/String: the scene objects as JSON (once, at t = 0)
- ``/nmm/words``       std_msgs/msg/String: one recognised word as JSON (at its t_end)
- ``/nmm/pointing``    geometry_msgs/msg/PoseStamped: a forearm ray; position = origin
  (elbow), orientation = the rotation taking +x to the ray direction; frame_id "base"
- ``/nmm/skeleton``    std_msgs/msg/String: joints and confidences as JSON
- ``/nmm/taps``        std_msgs/msg/String: a tapped object as JSON

Import reads these topics back into a session (``parse_session``), so data recorded on a
ROS rig can be replayed here after writing the same topics (or mapping yours onto them).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from nmm_hri.errors import MissingExtraError

TOPICS = {"scene": "/nmm/scene", "words": "/nmm/words", "pointing": "/nmm/pointing",
          "skeleton": "/nmm/skeleton", "taps": "/nmm/taps"}
STRING = "std_msgs/msg/String"
POSE = "geometry_msgs/msg/PoseStamped"


def _rosbags() -> tuple[Any, Any, Any]:
    try:
        from rosbags.rosbag2 import Reader, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingExtraError("rosbags", "distributed") from None
    return Reader, Writer, get_typestore(Stores.ROS2_HUMBLE)


def _quat_x_to(d: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the shortest rotation taking +x onto the unit vector d."""
    x = np.array([1.0, 0.0, 0.0])
    v = np.asarray(d, float)
    axis = np.cross(x, v)
    c = float(np.dot(x, v))
    if np.linalg.norm(axis) < 1e-9:
        return (0.0, 0.0, 0.0, 1.0) if c > 0 else (0.0, 0.0, 1.0, 0.0)
    q = np.array([*axis, 1.0 + c])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _x_axis(q: Any) -> list[float]:
    x, y, z, w = q.x, q.y, q.z, q.w
    return [1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)]


def export_session(session_path: str | Path, bag_path: str | Path, t0_ns: int = 0) -> Path:
    """Write a session file as a ROS 2 bag folder (sqlite3 storage)."""
    from nmm_hri.nodes.codec import scene_to_dict
    from nmm_hri.session import load_session

    _, Writer, ts = _rosbags()
    s = load_session(session_path)
    String, PoseStamped = ts.types[STRING], ts.types[POSE]
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    Pose, Point, Quat = (ts.types["geometry_msgs/msg/Pose"], ts.types["geometry_msgs/msg/Point"],
                         ts.types["geometry_msgs/msg/Quaternion"])

    def ns(t: float) -> int:
        return t0_ns + round(t * 1e9)

    out = Path(bag_path)
    with Writer(out, version=8) as w:
        conns = {k: w.add_connection(topic, POSE if k == "pointing" else STRING, typestore=ts)
                 for k, topic in TOPICS.items()}

        def put(kind: str, t: float, msg: Any) -> None:
            w.write(conns[kind], ns(t), ts.serialize_cdr(msg, msg.__msgtype__))

        scene = scene_to_dict(s.scene)
        scene["description"] = s.model.description
        put("scene", 0.0, String(json.dumps(scene)))
        for word in s.words:
            put("words", word.t_end, String(json.dumps(
                {"text": word.text, "t_start": word.t_start, "t_end": word.t_end,
                 "confidence": word.confidence, "raw": word.raw})))
        for r in s.rays:
            stamp = Time(sec=ns(r.t) // 1_000_000_000, nanosec=ns(r.t) % 1_000_000_000)
            put("pointing", r.t, PoseStamped(
                Header(stamp=stamp, frame_id="base"),
                Pose(Point(*r.origin), Quat(*_quat_x_to(r.direction)))))
        for k in s.skeletons:
            put("skeleton", k.t, String(json.dumps(
                {"t": k.t, "joints": {n: list(v) for n, v in k.joints.items()},
                 "confidence": k.confidence})))
        for t, obj in s.taps:
            put("taps", t, String(json.dumps({"t": t, "object": obj})))
    return out


def import_session(bag_path: str | Path) -> dict[str, Any]:
    """Read a bag with the NMM topics into a session dict (validate with parse_session)."""
    Reader, _, ts = _rosbags()
    data: dict[str, Any] = {"format": "nmm-hri-session", "version": 1, "scene": [],
                            "words": [], "rays": [], "skeletons": [], "taps": []}
    by_topic = {v: k for k, v in TOPICS.items()}
    t0: int | None = None
    with Reader(Path(bag_path)) as r:
        conns = [c for c in r.connections if c.topic in by_topic]
        for conn, stamp, raw in r.messages(connections=conns):
            kind = by_topic[conn.topic]
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if kind == "scene":
                t0 = stamp if t0 is None else t0
                scene = json.loads(msg.data)
                data["description"] = scene.get("description", "imported from a ROS bag")
                data["robot"] = {"holding": scene.get("holding")}
                data["scene"] = scene["objects"]
            elif kind == "pointing":
                t = (stamp - (t0 or 0)) / 1e9
                p = msg.pose.position
                d = _x_axis(msg.pose.orientation)
                data["rays"].append({"t": max(0.0, t), "origin": [p.x, p.y, p.z],
                                     "direction": d})
            elif kind == "words":
                data["words"].append(json.loads(msg.data))
            elif kind == "skeleton":
                data["skeletons"].append(json.loads(msg.data))
            else:
                data["taps"].append(json.loads(msg.data))
    if not data["scene"]:
        raise ValueError(f"{bag_path}: no {TOPICS['scene']} message; the scene is needed")

    return data


__all__ = ["TOPICS", "export_session", "import_session"]
