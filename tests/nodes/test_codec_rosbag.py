"""Wire encodings round-trip; sessions survive a ROS 2 bag; key patterns; programs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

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
)
from nmm_hri.nodes.codec import BUFFER_ENCODING, JSON_ENCODING, CodecError, decode, encode
from nmm_hri.nodes.keys import Keys
from nmm_hri.nodes.stages import program_from_json
from nmm_hri.pipeline import interpret
from nmm_hri.session import load_session, parse_session


def test_every_message_round_trips() -> None:
    msgs = [
        Word("pour", 1.0, 1.3, 0.8, "poor"),
        PointingRay(0.5, (0.1, 0.2, 0.3), (0.6, 0.0, 0.8), True, "right"),
        Skeleton(0.5, {"right_wrist": (0.1, 0.2, 0.3)}, {"right_wrist": 0.9}),
        SceneState((SceneObject("cup", "cup", "red", (0.3, 0.1, 0.04), 0.09, 0.07, True),),
                   holding="cup"),
        ExecutionResult(ExecutionStatus.STOPPED, (StepOutcome(0, "pick", False, "x", 1.0),), "m"),
        {"type": "eos", "run": 3},
    ]
    for m in msgs:
        payload, enc = encode(m)
        assert enc == JSON_ENCODING and decode(payload) == m


def test_frames_and_audio_travel_as_raw_buffers() -> None:
    rng = np.random.default_rng(0)
    f = RGBDFrame(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8),
                  rng.random((48, 64), dtype=np.float32), CameraIntrinsics(64, 48, 60, 60, 32, 24),
                  np.eye(4), 2.5)
    payload, enc = encode(f)
    assert enc == BUFFER_ENCODING and len(payload) < 64 * 48 * 7 + 600
    g = decode(payload)
    np.testing.assert_array_equal(g.colour, f.colour)
    np.testing.assert_array_equal(g.depth_m, f.depth_m)
    assert g.intrinsics == f.intrinsics and g.t == 2.5
    a = decode(encode(AudioChunk(np.ones(160, np.float32), 16000, 0.1))[0])
    assert a.sample_rate_hz == 16000 and len(a.samples) == 160
    with pytest.raises(CodecError):
        decode(b"not json")


def test_keys_are_namespaced_per_rig() -> None:
    k = Keys("lab1")
    assert k.words == "nmm/lab1/speech/words"
    assert k.rgbd("cam2") == "nmm/lab1/sensors/camera/cam2/rgbd"
    assert k.stage_of(k.alive("fusion")) == "fusion"


def test_program_from_the_wire_equals_the_planned_one() -> None:
    s = load_session("examples/pick_cup_pour_bowl_90.json")
    o = interpret(s.words, s.rays, s.scene, skeletons=s.skeletons, taps=s.taps)
    assert o.program is not None
    assert program_from_json(o.to_json()["program"]).steps == o.program.steps


@pytest.mark.parametrize("name", ["pick_cup_pour_bowl_90", "push_plate_near"])
def test_a_session_survives_a_ros2_bag(tmp_path: Path, name: str) -> None:
    pytest.importorskip("rosbags")
    from nmm_hri.nodes.rosbag import export_session, import_session

    path = f"examples/{name}.json"
    bag = export_session(path, tmp_path / "bag", t0_ns=1_700_000_000_000_000_000)
    back = parse_session(import_session(bag))
    orig = load_session(path)
    assert back.words == orig.words and back.scene == orig.scene
    assert len(back.rays) == len(orig.rays)
    for a, b in zip(back.rays, orig.rays, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-9)
        np.testing.assert_allclose(a.direction, b.direction, atol=1e-9)
        np.testing.assert_allclose(a.origin, b.origin, atol=1e-12)
    o1 = interpret(orig.words, orig.rays, orig.scene, skeletons=orig.skeletons, taps=orig.taps)
    o2 = interpret(back.words, back.rays, back.scene, skeletons=back.skeletons, taps=back.taps)
    assert o1.to_json()["program"] == o2.to_json()["program"]
