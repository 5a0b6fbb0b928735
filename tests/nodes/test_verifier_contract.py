"""The same safety on every path: what the single process refuses, the execution node
refuses for the same reason; every stop word stops the node's robot."""

from __future__ import annotations

from typing import Any

import pytest

pytest.importorskip("mujoco")

from nmm_hri.execute.twin import twin_world_from_scene  # noqa: E402
from nmm_hri.messages import ActionProgram, Skeleton, SkillCall, Verdict, Word  # noqa: E402
from nmm_hri.nodes.codec import scene_to_dict  # noqa: E402
from nmm_hri.nodes.keys import Keys  # noqa: E402
from nmm_hri.nodes.stages import ExecutionNode  # noqa: E402
from nmm_hri.runtime import InteractionSystem  # noqa: E402
from nmm_hri.session.synth import default_scene  # noqa: E402
from nmm_hri.verify import Verifier  # noqa: E402


class _Bus:
    """What a node needs of the bus, in memory: the messages it publishes."""

    def __init__(self) -> None:
        self.keys = Keys("contract")
        self.sent: list[tuple[str, Any]] = []

    def publish(self, key: str, msg: Any, origin: float | None = None) -> None:
        self.sent.append((key, msg))

    def subscribe(self, key: str, handler: Any) -> None:
        pass

    def report(self, text: str, **fields: Any) -> None:
        self.sent.append(("event", {"text": text, **fields}))


class _Meta:
    stage, sent, origin, key = "test", 0.0, 0.0, "k"


SCENE = default_scene()
CUP = SCENE.get("cup_red")
assert CUP is not None
PICK = ActionProgram((SkillCall("pick", (("object", "cup_red"),)),))
HAND_ON_CUP = Skeleton(0.0, {"right_wrist": CUP.position}, {"right_wrist": 0.9})


def _node_result(node: ExecutionNode, program: ActionProgram) -> dict[str, Any]:
    msg = {"run": 1, "scene": scene_to_dict(SCENE),
           "outcome": {"verdict": "ok", "reason": "", "planner": "rules",
                       "program": [c.as_dict() for c in program.steps]}}
    node._on_outcome(msg, _Meta())  # type: ignore[arg-type]
    results = [m for k, m in node.bus.sent if k == node.keys.result]
    assert results, node.bus.sent
    return results[-1]


@pytest.mark.parametrize("robot", ["none", "sim", "ur:192.0.2.1"])
def test_a_program_too_near_the_person_is_refused_on_every_path(robot: str) -> None:
    # the bare verifier alone lets it through: the gap this contract closes
    assert Verifier().verify(PICK, SCENE)[1] is not None
    system = InteractionSystem(twin_world_from_scene(SCENE), skeleton_source=lambda: HAND_ON_CUP)
    report, verified = system.verifier.verify(PICK, SCENE)
    assert verified is None and report.verdict is not Verdict.OK
    # the real arm's node refuses before it connects (192.0.2.1 is a documentation address:
    # nothing answers there)
    node = ExecutionNode(_Bus(), robot=robot, require=())  # type: ignore[arg-type]
    node._on_skeleton(HAND_ON_CUP, _Meta())  # type: ignore[arg-type]
    result = _node_result(node, PICK)
    assert result["status"] == "refused"
    assert report.reason in result["message"], (report.reason, result["message"])
    assert node.robot is None  # nothing was connected


def test_the_node_runs_what_both_paths_accept() -> None:
    node = ExecutionNode(_Bus(), robot="none", require=())  # type: ignore[arg-type]
    result = _node_result(node, PICK)
    assert result["status"] == "succeeded", result


@pytest.mark.parametrize("said", ["stop", "Halt!", "freeze", "please stop"])
def test_every_stop_word_stops_the_node(said: str) -> None:
    node = ExecutionNode(_Bus(), robot="none", require=())  # type: ignore[arg-type]
    stopped: list[bool] = []

    class _Executor:
        def stop(self) -> None:
            stopped.append(True)

    node.executor, node.running_run = _Executor(), 1
    node._on_word(Word(said, 0.0, 0.3), _Meta())  # type: ignore[arg-type]
    assert stopped == [True]


def test_the_execution_node_refuses_an_unknown_robot_listing_the_kinds() -> None:
    from nmm_hri.config import ConfigError

    with pytest.raises(ConfigError, match="robots are: sim, ur:HOST"):
        ExecutionNode(_Bus(), robot="kuka")  # type: ignore[arg-type]
