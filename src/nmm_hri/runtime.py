"""The interaction runtime: one command at a time, from what is heard and seen to motion.

    system = build_system(SystemConfig())   # nmm_hri.system: the one composition root
                                        # (or InteractionSystem(world, robot=...) directly)
    system.begin()                      # a new command, with the scene as it is now
    system.hear(word); system.see(ray)  # streams, in time order (or tap(object_id))
    outcome = system.poll(now)          # every POLL_TICK_S: the outcome once a pause ends it
    outcome = system.close()            # or now: fusion -> planning -> verification
    result = system.execute(outcome)    # only if outcome.verdict is ok (and confirmed)
    system.stop()                       # from any thread, any state

The speed cap, every check and the executor share one plan per program (a PlanCache): the
arm runs the plans that were verified, planned and verified again only if the scene moved.
Everything is journalled before it takes effect when a journal is given. The demo, the web
UI and the nodes drive the same object. The verifier also keeps the arm away from the
person (verify/person.py): the latest skeleton given to see_skeleton(), else the simulated
person; near a tracked hand a program is slowed to the hand speed cap before it is verified.
While the arm moves the person is watched too: a tracked hand, arm or head that comes
within PersonLimits.stop_m of the gripper stops it (not during a hand-over, which comes to
them). The robot is given (default: the simulated UR3e of the world); the limits too.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nmm_hri.config import PersonLimits
from nmm_hri.execute.executor import Executor
from nmm_hri.fusion import CommandFuser, FusionConfig
from nmm_hri.fusion.clarify import answer_clarification
from nmm_hri.fusion.fuser import POLL_TICK_S as POLL_TICK_S  # the drivers' poll tick
from nmm_hri.journal import Journal, JournalError
from nmm_hri.messages import (
    ActionProgram,
    ExecutionResult,
    ExecutionStatus,
    PointingRay,
    SceneState,
    Skeleton,
    StepOutcome,
    Verdict,
    Word,
)
from nmm_hri.motion.plans import PlanCache
from nmm_hri.pipeline import Outcome, plan_and_verify
from nmm_hri.planning.base import Planner
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.robot.base import Robot
from nmm_hri.robot.kinematics import fk_tool
from nmm_hri.sim.robot import SimRobot
from nmm_hri.sim.world import SimWorld
from nmm_hri.verify import Check, Verifier
from nmm_hri.verify.person import (
    cap_speed_near_hands,
    person_checks,
    planned_with,
    tracked_points,
)

EventSink = Callable[[str, dict[str, Any]], None]
# how a runtime gets its verifier: (world, where the person is, the shared plans)
VerifierFactory = Callable[[SimWorld, Callable[[], Skeleton | None], PlanCache], Verifier]
PERSON_STOP_M = PersonLimits().stop_m  # the defaults, by their older names
PERSON_WATCH_S = PersonLimits().watch_s


@dataclass(frozen=True)
class Stages:
    """Which implementation each stage uses (reported in logs and on the page)."""

    scene: str = "simulator truth"
    pointing: str = "simulator truth"
    speech: str = "scripted text"
    planner: str = "rules"


def sim_checks(world: SimWorld, plans: PlanCache | None = None) -> list[Check]:
    """The simulator's verifier checks (reachability, clearance), when available."""
    from nmm_hri.sim import checks

    return list(checks.sim_checks(world, plans))


def full_verifier(world: SimWorld, person: Callable[[], Skeleton | None],
                  plans: PlanCache, limits: PersonLimits | None = None) -> Verifier:
    """The one verifier recipe of every path that moves an arm (this runtime, the execution
    node): the program's own checks, reachability and clearance in the simulator (a twin of
    the scene), and the person checks (hand speed, clearance, tool box) within limits."""
    limits = limits or PersonLimits()
    person_limits = person_checks(person, hand_radius_m=limits.hand_radius_m,
                                  hand_cap_m_s=limits.hand_cap_m_s,
                                  clearance_m=limits.clearance_m, plans=plans)
    return Verifier(extra_checks=[*sim_checks(world, plans), *person_limits], plans=plans)


class InteractionSystem:
    def __init__(
        self,
        world: SimWorld,
        *,
        robot: Robot | None = None,
        limits: PersonLimits | None = None,
        planner: Planner | None = None,
        journal: Journal | None = None,
        fusion_config: FusionConfig | None = None,
        scene_source: Callable[[], SceneState] | None = None,
        events: EventSink | None = None,
        stages: Stages | None = None,
        skeleton_source: Callable[[], Skeleton | None] | None = None,
        verifier: VerifierFactory | None = None,
    ) -> None:
        self.world = world
        # the arm that moves: given by the composition root (a fault-injecting one in the
        # fault campaign), else the simulated UR3e of this world
        self.robot: Robot = robot if robot is not None else SimRobot(world)
        self.robot.connect()
        self.limits = limits or PersonLimits()
        self.planner = planner or RulePlanner()
        self._skeleton: Skeleton | None = None
        self._skeleton_source = skeleton_source
        # one plan per program and scene for the speed cap, every check and the executor
        self.plans = PlanCache(joints=lambda: world.data.qpos[:6])
        self._planned = planned_with(self.plans)
        if verifier is None:
            self.verifier = full_verifier(world, self.person, self.plans, self.limits)
        else:
            self.verifier = verifier(world, self.person, self.plans)
        # a program whose scene changed mid-run goes back to this verifier before it moves
        self.executor = Executor(self.robot, world, on_step=self._on_step,
                                 verify_again=self.verifier.verify)
        self.journal = journal
        self.fusion_config = fusion_config or FusionConfig()
        self._scene_source = scene_source
        self._events = events
        self.stages = stages or Stages(planner=self.planner.name)
        self._fuser: CommandFuser | None = None
        self.pending: Outcome | None = None  # a command waiting for the user's answer
        self._scene: SceneState | None = None
        self._lock = threading.Lock()
        self.busy = False
        self._skill: str | None = None  # the step running now
        self._person_stop: str | None = None  # why the person watch stopped the arm

    # ------------------------------------------------------------------ state
    def holding(self) -> str | None:
        held = self.executor.held
        return held.obj.id if held is not None else None

    def person(self) -> Skeleton | None:
        """Where the person is now: the given source, the last skeleton seen, or the
        simulated person."""
        if self._skeleton_source is not None:
            return self._skeleton_source()
        return self._skeleton if self._skeleton is not None else self.world.skeleton()

    def slow_near_hands(self, program: ActionProgram, scene: SceneState) -> ActionProgram:
        """The unverified program with its steps near a tracked hand slowed to the cap."""
        return cap_speed_near_hands(program, scene, self.person(),
                                    radius_m=self.limits.hand_radius_m,
                                    cap_m_s=self.limits.hand_cap_m_s, planned=self._planned)

    def scene(self) -> SceneState:
        if self._scene_source is not None:
            scene = self._scene_source()
            return SceneState(scene.objects, self.holding())
        return self.world.scene_state(holding=self.holding())

    def _emit(self, kind: str, payload: dict[str, Any]) -> bool:
        """Journal then publish an event; False when the journal could not keep it."""
        kept = True
        if self.journal is not None:
            try:
                self.journal.append(kind, payload, session_t=self.world.time)
            except JournalError as exc:  # the record could not be kept: say so, go on safely
                payload = {**payload, "journal_error": str(exc)}
                kind = f"{kind}!unjournalled"
                kept = False
        if self._events is not None:
            self._events(kind, payload)
        return kept

    # ------------------------------------------------------------------ a command
    def begin(self) -> SceneState:
        """Start listening for a new command with the scene as it is now."""
        self._scene = self.scene()
        self._fuser = CommandFuser(self._scene.objects, config=self.fusion_config,
                                   holding=self._scene.holding)
        self._emit("command_start", {"objects": [o.id for o in self._scene.objects],
                                     "holding": self._scene.holding})
        return self._scene

    def _need_fuser(self) -> CommandFuser:
        if self._fuser is None:
            self.begin()
        assert self._fuser is not None
        return self._fuser

    def hear(self, word: Word) -> None:
        self._emit("word", {"text": word.text, "raw": word.raw, "t_start": word.t_start,
                            "t_end": word.t_end, "confidence": word.confidence})
        self._need_fuser().add_word(word)

    def see(self, ray: PointingRay) -> None:
        self._need_fuser().add_ray(ray)

    def see_skeleton(self, skeleton: Skeleton) -> None:
        self._skeleton = skeleton
        self._need_fuser().add_skeleton(skeleton)

    def tap(self, object_id: str, t: float | None = None) -> None:
        t = self.world.time if t is None else t
        self._emit("tap", {"object": object_id, "t": t})
        self._need_fuser().add_selection(object_id, t)

    def poll(self, now: float) -> Outcome | None:
        """Close the command if a pause has ended it by `now` (call every POLL_TICK_S).

        now: the speech clock, the time up to which the listener knows what was said: while
        a word is being spoken (voice activity) but not yet recognised, its start."""
        fuser = self._need_fuser()
        if fuser.poll(now) is None:
            return None
        return self.close()

    def close(self) -> Outcome:
        """Close the command: fuse, plan, verify. Never moves the robot."""
        fuser = self._need_fuser()
        assert self._scene is not None
        sequence = fuser.finish()
        outcome = plan_and_verify(sequence, self._scene, planner=self.planner,
                                  verifier=self.verifier, adjust=self.slow_near_hands)
        self._fuser = None
        self.pending = outcome if outcome.verdict is Verdict.CLARIFY else None
        self._emit("outcome", outcome.to_json())
        return outcome

    def answer(self, words: Sequence[Word] = (), tapped: str | None = None) -> Outcome | None:
        """Answer the open question ("which cup?") with words ("the red one") or a tap.

        Returns the new outcome, or None when no question is open."""
        if self.pending is None or self._scene is None:
            return None
        self._emit("answer", {"words": [w.text for w in words], "tapped": tapped})
        sequence = answer_clarification(self.pending.sequence, self._scene.objects, words,
                                        tapped)
        outcome = plan_and_verify(sequence, self._scene, planner=self.planner,
                                  verifier=self.verifier, adjust=self.slow_near_hands)
        self.pending = outcome if outcome.verdict is Verdict.CLARIFY else None
        self._emit("outcome", outcome.to_json())
        return outcome

    # ------------------------------------------------------------------ motion
    def execute(self, outcome: Outcome) -> ExecutionResult:
        """Run a verified outcome. Anything else is refused without moving."""
        if outcome.verdict is not Verdict.OK or outcome.verified is None:
            result = ExecutionResult(ExecutionStatus.FAILED, (),
                                     f"not executed: {outcome.verdict.value}: {outcome.reason}")
            self._emit("refused", {"reason": result.message})
            return result
        with self._lock:
            if self.busy:
                return ExecutionResult(ExecutionStatus.FAILED, (), "the robot is busy")
            self.busy = True
        try:
            steps = outcome.verified.program.steps
            if not self._emit("execute", {"program": [c.as_dict() for c in steps]}):
                return ExecutionResult(ExecutionStatus.FAILED, (), "not executed: the journal "
                                       "cannot be written (is the disk full?), and nothing "
                                       "moves without a record")
            scene = self.scene()
            self._person_stop = None
            watch = self._person_watch()
            self.world.add_step_hook(watch)
            try:
                result = self.executor.run(outcome.verified, scene)
            finally:
                self.world.remove_step_hook(watch)
                self._skill = None
            if self._person_stop is not None and result.status is ExecutionStatus.STOPPED:
                result = dataclasses.replace(result, message=f"{self._person_stop}; "
                                                             f"{result.message}")
            self._emit("result", {"status": result.status.value, "message": result.message,
                                  "steps": [_step_json(s) for s in result.steps]})
            return result
        finally:
            self.busy = False

    def stop(self) -> None:
        """Halt the arm at once and abandon the program; safe from any thread and state."""
        self._emit("stop", {"busy": self.busy})
        self.executor.stop()

    def _person_watch(self) -> Callable[[SimWorld], None]:
        """A step hook: every limits.watch_s, stop the arm if the person is too near."""
        due = [self.world.time]
        stop_m, watch_s = self.limits.stop_m, self.limits.watch_s

        def watch(world: SimWorld) -> None:
            if world.time < due[0] or self._person_stop is not None \
                    or self._skill == "hand_over":
                return
            due[0] = world.time + watch_s
            body = tracked_points(self.person())
            if not body:
                return
            tool = fk_tool(world.data.qpos[:6])[:3, 3]
            joint, p = min(body.items(), key=lambda kv: float(np.linalg.norm(
                np.asarray(kv[1]) - tool)))
            d = float(np.linalg.norm(np.asarray(p) - tool))
            if d < stop_m:
                self._person_stop = (f"stopped: your {joint.replace('_', ' ')} came within "
                                     f"{d * 100:.0f} cm of the gripper")
                self._emit("person_stop", {"joint": joint, "distance_m": d})
                self.executor.stop()

        return watch

    def _on_step(self, index: int, plan: Any) -> None:
        call = getattr(plan, "call", None)
        self._skill = getattr(call, "skill", None)
        self._emit("step", {"index": index, "skill": getattr(call, "skill", str(plan))})


def _step_json(s: StepOutcome) -> dict[str, Any]:
    return {"index": s.index, "skill": s.skill, "ok": s.ok, "message": s.message,
            "duration_s": round(s.duration_s, 3)}
