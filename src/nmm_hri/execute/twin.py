"""The simulated twin of a real arm: every program dry-run from the arm's measured joints
in a SimWorld built from the scene, before the real arm moves (``run_with_twin_check``).

It drives the executor on the simulated UR3e, so it lives beside the executor, above both
the simulator and the robot drivers (robot/ holds only drivers and kinematics).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nmm_hri.errors import RobotError
from nmm_hri.messages import ExecutionResult, ExecutionStatus, SceneState
from nmm_hri.motion.skills import radial_yaw
from nmm_hri.robot.base import Robot
from nmm_hri.robot.ur_rtde import URRTDERobot
from nmm_hri.verify.verified import VerifiedProgram


class TwinRefused(RobotError):
    """The simulated twin found a problem with the program: the real arm did not move."""


@dataclass(frozen=True)
class TwinCheck:
    """What the simulated twin made of a program: ok, why not, and its result."""

    ok: bool
    reason: str
    result: ExecutionResult | None = None
    sim_seconds: float = 0.0


ProgramRunner = Callable[[Robot, VerifiedProgram, SceneState], ExecutionResult]


def executor_runner(robot: Robot, verified: VerifiedProgram, scene: SceneState
                    ) -> ExecutionResult:
    """Run a program with the project's Executor (nmm_hri.execute)."""
    from nmm_hri.execute.executor import Executor

    if isinstance(robot, URRTDERobot):
        robot.scene = scene
    return Executor(robot).run(verified, scene)


def twin_world_from_scene(scene: SceneState) -> Any:
    """A SimWorld whose objects stand where the scene (perception) says they are."""
    from nmm_hri.sim.scene import KINDS, PlacedObject, SceneSpec
    from nmm_hri.sim.world import SimWorld

    unknown = [o.id for o in scene.objects if o.cls not in KINDS]
    if unknown:
        raise TwinRefused(f"the twin has no model for {', '.join(unknown)}; classes it knows: "
                          f"{', '.join(sorted(KINDS))}")
    spec = SceneSpec(tuple(
        PlacedObject(o.id, o.cls, o.colour, o.position[0], o.position[1],
                     yaw=radial_yaw(o.position[0], o.position[1]))
        for o in scene.objects))
    return SimWorld(spec)


def dry_run_in_twin(verified: VerifiedProgram, joints_rad: Sequence[float],
                    scene: SceneState, *, runner: ProgramRunner | None = None,
                    world_factory: Callable[[SceneState], Any] | None = None,
                    max_unplanned_contacts: int = 0) -> TwinCheck:
    """Run the program in the simulated twin starting from the real arm's joints.

    ok is False when the twin's run does not succeed or the arm touches an object it was
    not meant to (reason says which)."""
    import mujoco

    from nmm_hri.sim.robot import SimRobot

    world = (world_factory or twin_world_from_scene)(scene)
    try:
        q = np.asarray(joints_rad, dtype=float)
        world.data.qpos[:6] = q
        world.data.qvel[:6] = 0.0
        world.data.ctrl[:6] = q
        mujoco.mj_forward(world.model, world.data)
        robot = SimRobot(world)
        robot.connect()
        t0 = world.time
        result = (runner or executor_runner)(robot, verified, scene)
        sim_s = world.time - t0
        if result.status is not ExecutionStatus.SUCCEEDED:
            return TwinCheck(False, f"in the simulated twin: {result.message}", result, sim_s)
        contacts = robot.unplanned_contacts
        if len(contacts) > max_unplanned_contacts:
            _, part, obj = contacts[0]
            return TwinCheck(False, f"in the simulated twin the arm ({part}) touched {obj}",
                             result, sim_s)
        return TwinCheck(True, "the simulated twin ran it without a problem", result, sim_s)
    finally:
        world.close()


def run_with_twin_check(robot: Robot, verified: VerifiedProgram, scene: SceneState, *,
                        runner: ProgramRunner | None = None,
                        twin: Callable[..., TwinCheck] = dry_run_in_twin) -> ExecutionResult:
    """Dry-run in the twin from the robot's current joints; run on the robot only if ok.

    Raises TwinRefused (nothing moved) with the twin's reason."""
    run = runner or executor_runner
    check = twin(verified, robot.state().joints_rad, scene, runner=run)
    if not check.ok:
        raise TwinRefused(f"not run on the real arm: {check.reason}")
    return run(robot, verified, scene)
