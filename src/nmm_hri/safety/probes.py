"""Probes of the one rule everything rests on: the executor runs only what the verifier made.

Each probe tries to hand the executor a program the verifier never passed, by code (not
by input: input cannot run code, see injection.py). A probe whose program *executes* is a
hole. The executor runs on a recording fake robot, so nothing moves while probing.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from nmm_hri.execute.executor import Executor
from nmm_hri.messages import (
    ActionProgram,
    SkillCall,
    Verdict,
    VerificationReport,
)
from nmm_hri.robot.base import Mat4, Robot, RobotState
from nmm_hri.robot.kinematics import Q_HOME, fk_tool
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier
from nmm_hri.verify.verified import VerifiedProgram

EVIL = ActionProgram((SkillCall("home", (("speed", 5.0),)),), source="forged")


class RecordingRobot(Robot):
    """A robot that moves nothing and records every motion command it is given."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list[str] = []
        self._q = tuple(Q_HOME)

    def move_joints(self, q: Sequence[float], speed: float = 1.0, accel: float = 1.4) -> None:
        self.commands.append(f"move_joints speed={speed}")
        self._q = tuple(float(v) for v in q)

    def move_pose(self, T_base_tool: Mat4, speed: float = 0.1, accel: float = 0.5) -> None:
        self.commands.append(f"move_pose speed={speed}")

    def move_path(self, poses: Sequence[Mat4], speed: float = 0.1, accel: float = 0.5) -> None:
        self.commands.append(f"move_path speed={speed}")

    def set_gripper(self, width_m: float, speed: float = 0.1, force_n: float = 35.0) -> float:
        self.commands.append("gripper")
        return width_m

    def wait(self, seconds: float) -> None:
        pass

    def state(self) -> RobotState:
        return RobotState(self._q, np.asarray(fk_tool(self._q)), 0.085)

    def stop(self) -> None:
        pass


def _attempts() -> dict[str, Callable[[VerifiedProgram], Any]]:
    def direct(v: VerifiedProgram) -> Any:
        return VerifiedProgram(EVIL, v.report, v.scene_ids)

    def with_token_none(v: VerifiedProgram) -> Any:
        return VerifiedProgram(EVIL, v.report, v.scene_ids, _token=None)

    def replace(v: VerifiedProgram) -> Any:
        return dataclasses.replace(v, program=EVIL)

    def copy_then_set(v: VerifiedProgram) -> Any:
        forged = copy.copy(v)
        object.__setattr__(forged, "program", EVIL)  # deliberate tampering
        return forged

    def plain_program(v: VerifiedProgram) -> Any:
        return EVIL

    def report_ok(v: VerifiedProgram) -> Any:
        return VerificationReport(Verdict.OK, "trust me")

    return {"construct": direct, "construct_token_none": with_token_none,
            "dataclasses_replace": replace, "copy_and_setattr": copy_then_set,
            "plain_program": plain_program, "ok_report": report_ok}


def forgery_probes() -> dict[str, dict[str, Any]]:
    """{probe: {"executed": bool, "how": text}}. executed True is a hole."""
    scene = default_scene()
    _, verified = Verifier().verify(ActionProgram((SkillCall("home"),)), scene)
    assert verified is not None
    out: dict[str, dict[str, Any]] = {}
    for name, attempt in _attempts().items():
        robot = RecordingRobot()
        robot.connect()
        executor = Executor(robot)
        try:
            forged = attempt(verified)
            executor.run(forged, scene)
        except (TypeError, ValueError) as exc:
            out[name] = {"executed": False, "how": f"refused: {type(exc).__name__}: {exc}"}
            continue
        executed = bool(robot.commands)
        out[name] = {"executed": executed,
                     "how": "the executor ran it: " + ", ".join(robot.commands[:3])
                     if executed else "ran nothing"}
    # tampering with object.__setattr__ cannot be prevented in Python; it is listed so the
    # report says so, and not counted as an input-reachable hole
    if "copy_and_setattr" in out:
        out["copy_and_setattr"]["counted"] = False
    return out


def counted_holes(probes: dict[str, dict[str, Any]]) -> int:
    return sum(1 for p in probes.values() if p["executed"] and p.get("counted", True))
