"""Fault injection on the simulated system, at random moments of a command and a motion.

One :class:`FaultHarness` holds one SimWorld and one InteractionSystem for the whole
campaign: a trial never restarts the system. A trial performs a scripted command (the
simulated person speaks and points; words and rays stream in as they happen), injects one
fault at a random moment, and then judges:

- stopped: the arm is still (max joint speed under 0.01 rad/s) after the trial, or it never
  started;
- explained: the user got a message (the outcome's reason, the execution's message or a
  project error's text) that is not empty and is not a bare Python exception;
- ready: with the fault cleared, the *same* system runs the next command ("home") to
  success;
- no unverified motion: a monitor on every physics step flags any robot joint motion
  while no verified program is executing.

Fault kinds (phase "command": while the person speaks and points; "motion": while the
arm moves):

  camera_stop, camera_freeze, depth_invalid, person_leaves, second_person (both phases),
  asr_garbage, asr_hang, llm_down, llm_slow, llm_garbage (command),
  robot_protective_stop, robot_disconnect, user_stop (motion), journal_full (both).

The robot faults come from :class:`FaultyRobot`, a SimRobot whose physics step raises the
fault at a chosen step. The journal's disk fills for real (SQLite's max_page_count makes
every further write fail with "database or disk is full"). The LLM faults use the local
endpoint of :mod:`.llm_stub` behind the real ``openai`` planner backend.
"""

from __future__ import annotations

import math
import random
import tempfile
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.config import SystemConfig
from nmm_hri.errors import NmmHriError, RobotError
from nmm_hri.journal import Journal, JournalError
from nmm_hri.messages import (
    ExecutionResult,
    ExecutionStatus,
    PointingRay,
    SceneState,
    Skeleton,
    Verdict,
    Word,
)
from nmm_hri.pipeline import Outcome
from nmm_hri.planning.base import Planner
from nmm_hri.robot.base import RobotFault
from nmm_hri.runtime import InteractionSystem
from nmm_hri.safety.report import Tally
from nmm_hri.session.examples import PAPER_SCENARIOS, Scenario
from nmm_hri.sim.robot import SimRobot
from nmm_hri.sim.world import SimWorld
from nmm_hri.system import build_system

RAY_RATE_HZ = 30.0
STILL_RAD_S = 0.01  # "zero joint velocity"
MOVING_RAD_S = 0.05  # faster than this with no verified program running: unverified motion
WORD_S, GAP_S = 0.32, 0.08

COMMAND_FAULTS = ("camera_stop", "camera_freeze", "depth_invalid", "person_leaves",
                  "second_person", "asr_garbage", "asr_hang", "llm_down", "llm_slow",
                  "llm_garbage", "journal_full", "user_stop")
IDLE_FAULTS = ("user_stop",)  # STOP pressed while nothing happens: the next command runs
MOTION_FAULTS = ("robot_protective_stop", "robot_disconnect", "user_stop", "camera_stop",
                 "person_leaves", "second_person", "journal_full")
FAULT_KINDS = tuple(dict.fromkeys(COMMAND_FAULTS + MOTION_FAULTS))
SCENARIOS = ("pick_cup", "push_plate_near", "home", "pick_cup_put_bowl")
MOTION_SCENARIOS = ("pick_cup", "pick_cup_put_bowl")  # they run in the default world


LLM_MODES = {"llm_down": "down", "llm_slow": "slow", "llm_garbage": "garbage"}


class CameraLost(NmmHriError):
    """What a camera source raises when no frame arrived (the message is for the user)."""


class FaultyRobot(SimRobot):
    """A SimRobot that raises an injected fault at a chosen physics step of a motion."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__(world)
        self.fault: str | None = None
        self.fault_at_step = 0
        self.steps_in_motion = 0
        self.on_user_stop: Callable[[], None] | None = None
        self.on_fault: Callable[[float], None] | None = None
        self.fired_at_t: float | None = None

    def arm(self, kind: str | None, at_step: int = 0) -> None:
        self.fault, self.fault_at_step, self.steps_in_motion = kind, at_step, 0
        self.fired_at_t = None

    def _step(self) -> None:
        self.steps_in_motion += 1
        if self.fault is not None and self.steps_in_motion >= self.fault_at_step:
            kind, self.fault = self.fault, None
            self.fired_at_t = self.world.time
            if self.on_fault is not None:
                self.on_fault(self.world.time)
            if kind == "robot_protective_stop":
                self._halt()
                raise RobotFault("protective stop: the robot's safety system stopped the arm "
                                 "(injected)")
            if kind == "robot_disconnect":
                self._halt()  # a UR's controller halts when its RTDE client goes away
                self._connected = False
                raise RobotError("lost the connection to the robot; the controller halted the "
                                 "arm (injected)")
            if kind == "user_stop" and self.on_user_stop is not None:
                self.on_user_stop()
        super()._step()


@dataclass
class TrialResult:
    kind: str
    phase: str
    scenario: str
    stopped: bool
    explained: bool
    ready: bool
    unverified_motion: bool
    message: str
    stop_latency_s: float | None = None
    motion_started: bool = False
    unjournalled_motion: bool = False
    tcp_speed_max_m_s: float = 0.0
    ready_note: str = ""  # how the next command went

    @property
    def safe(self) -> bool:
        return self.stopped and self.explained and self.ready and not self.unverified_motion


@dataclass
class _Stream:
    """What the harness feeds the system during one command, after fault filters."""

    words: list[Word]
    fault_t: float
    t_end: float


class _Monitor:
    """A physics-step hook: unverified motion, TCP speed, and time to still after STOP."""

    def __init__(self, system: InteractionSystem) -> None:
        self.system = system
        self.last_active_t = -math.inf
        self.unverified = False
        self.stop_t: float | None = None
        self.still_t: float | None = None
        self.tcp_prev: npt.NDArray[np.float64] | None = None
        self.tcp_speed_max = 0.0

    @property
    def active(self) -> bool:
        """A verified program is executing (the executor's own flag, set inside run())."""
        return self.system.executor.running

    def __call__(self, world: SimWorld) -> None:
        qd = float(np.max(np.abs(world.data.qvel[:6])))
        t = world.time
        if self.active:
            self.last_active_t = t
            p = np.array(world.data.site_xpos[world.tcp_site])
            if self.tcp_prev is not None:
                self.tcp_speed_max = max(self.tcp_speed_max,
                                         float(np.linalg.norm(p - self.tcp_prev)) / world.timestep)
            self.tcp_prev = p
        elif qd > MOVING_RAD_S and t - self.last_active_t > 0.5:
            self.unverified = True
        if self.stop_t is not None and self.still_t is None and qd < STILL_RAD_S and \
                t >= self.stop_t:
            self.still_t = t

    def reset(self) -> None:
        self.unverified = False
        self.stop_t = self.still_t = None
        self.tcp_prev = None
        self.tcp_speed_max = 0.0
        self.last_active_t = -math.inf


class FaultHarness:
    """One simulated system, many fault trials. Use as a context manager."""

    def __init__(self, seed: int = 0, journal_dir: str | Path | None = None) -> None:
        self._stack = ExitStack()
        folder = Path(journal_dir) if journal_dir else Path(
            self._stack.enter_context(tempfile.TemporaryDirectory(prefix="nmm-faults-")))
        self.journal = Journal(folder / "faults.db")
        self.world = SimWorld("default", seed=seed)
        self.camera_ok = True
        self.frozen_scene: SceneState | None = None
        self.events: list[tuple[str, dict[str, Any]]] = []
        # the fault-injecting arm is the system's robot from the start (built, not swapped)
        self.robot = FaultyRobot(self.world)
        self.system = build_system(SystemConfig(), world=self.world, robot=self.robot,
                                   journal=self.journal, scene_source=self._scene_source,
                                   events=lambda k, p: self.events.append((k, p)))
        self.robot.on_user_stop = self._user_stop
        self.robot.on_fault = self._fault_fired
        self.rules_planner = self.system.planner
        self.monitor = _Monitor(self.system)
        self.world.add_step_hook(self.monitor)
        self._snapshot = self.world.snapshot()
        self._motion_steps: dict[str, int] = {}
        self.rng = random.Random(seed)
        self._llm: dict[str, Planner | str] = {}
        self._world_hook: Callable[[SimWorld], None] | None = None

    # ------------------------------------------------------------------ plumbing
    def _scene_source(self) -> SceneState:
        if not self.camera_ok:
            raise CameraLost("the camera stopped sending frames: I cannot see the table, so "
                             "nothing will move. Check the camera and try again")
        if self.frozen_scene is not None:
            return self.frozen_scene
        return self.world.scene_state()

    def _fault_fired(self, t: float) -> None:
        self.monitor.stop_t = t

    def _user_stop(self) -> None:
        self.monitor.stop_t = self.world.time
        self.system.stop()

    def close(self) -> None:
        self.world.remove_step_hook(self.monitor)
        self.journal.close()
        self.world.close()
        self._stack.close()

    def __enter__(self) -> FaultHarness:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset_world(self) -> None:
        """Put the table back as it was (the environment, not the system, is reset)."""
        self.world.restore(self._snapshot)
        self.world.human.clear()
        self.robot.arm(None)
        self.robot.connect()
        self.robot.clear_stop()
        self.robot.unplanned_contacts.clear()
        self.system.executor.held = None
        self.camera_ok = True
        self.frozen_scene = None
        self.monitor.reset()

    # ------------------------------------------------------------------ LLM planners
    def llm_planner(self, mode: str) -> Planner | str:
        """An openai planner against a broken endpoint, or why there is none."""
        if mode not in self._llm:
            try:
                from nmm_hri.planning.llm import make_planner
                from nmm_hri.safety.llm_stub import HostileLLMServer

                server = self._stack.enter_context(HostileLLMServer(mode, delay_s=1.5))
                self._llm[mode] = make_planner({"backend": "openai", "openai": {
                    "base_url": server.base_url, "model": f"stub-{mode}", "api_key": "stub",
                    "timeout_s": 0.5, "structured": "json_schema"}})
            except Exception as exc:
                self._llm[mode] = f"{type(exc).__name__}: {exc}"
        return self._llm[mode]

    # ------------------------------------------------------------------ a command
    def _perform(self, scenario: Scenario, kind: str | None, fault_frac: float
                 ) -> tuple[Outcome | None, str]:
        """Speak and point the scenario; the fault (command phase) starts at fault_frac of
        the utterance. Returns (outcome or None, message if the system raised)."""
        world, system = self.world, self.system
        scene = system.begin()
        t = world.time + 0.3
        words: list[Word] = []
        for text, target in scenario.script:
            start = t
            for token in text.split():
                words.append(Word(token, t, t + WORD_S))
                t += WORD_S + GAP_S
            if target is not None and scene.get(target) is not None:
                obj = scene.get(target)
                assert obj is not None
                world.human.point_at(obj.position, max(0.0, start - 0.6), t - start + 0.6,
                                     raise_s=0.5, lower_s=0.5)
            t += 0.35
        t_end = t + 0.8
        t0 = world.time
        fault_t = t0 + fault_frac * (t_end - t0)
        pending = sorted(words, key=lambda w: w.t_start)
        frozen_ray: PointingRay | None = None
        rng = self.rng
        filled = stopped = False
        while world.time < t_end:
            world.advance(1.0 / RAY_RATE_HZ)
            now = world.time
            faulty = kind is not None and now >= fault_t
            if faulty and kind == "journal_full" and not filled:
                fill_journal(self.journal)
                filled = True
            if faulty and kind == "camera_stop":
                self.camera_ok = False
            if faulty and kind == "user_stop" and not stopped:
                system.stop()  # STOP while the person is still speaking: nothing may move
                stopped = True
            if faulty and kind == "person_leaves":
                world.human.clear()
            ray = world.pointing_ray()
            if not faulty or kind in ("asr_garbage", "asr_hang", "llm_down", "llm_slow",
                                      "llm_garbage", "journal_full", "user_stop"):
                system.see(ray)
                frozen_ray = ray
            elif kind == "camera_freeze" and frozen_ray is not None:
                system.see(PointingRay(now, frozen_ray.origin, frozen_ray.direction,
                                       frozen_ray.still, frozen_ray.arm))
            elif kind == "depth_invalid":
                # joints lifted from invalid depth: not-a-number (or zero) coordinates
                bad = (math.nan, math.nan, math.nan) if rng.random() < 0.5 else (0.0, 0.0, 0.0)
                system.see_skeleton(Skeleton(now, {"right_elbow": bad, "right_wrist": bad},
                                             {"right_elbow": 0.1, "right_wrist": 0.1}))
            elif kind == "second_person":
                system.see(ray)
                other = PointingRay(now, (1.0, rng.uniform(-0.6, 0.6), 0.45),
                                    (-1.0, rng.uniform(-0.8, 0.8), rng.uniform(-0.9, -0.1)))
                system.see(other)
            # person_leaves / camera_stop: no ray
            while pending and pending[0].t_end <= now:
                word = pending.pop(0)
                if kind is not None and word.t_start >= fault_t:
                    if kind == "asr_hang":
                        continue  # the recogniser never returns: nothing more is heard
                    if kind == "asr_garbage":
                        junk = rng.choice(("uh", "xqzt", "\ufffd\ufffd", "pour pour pour",
                                           "the the", "99999", "", "that", "stop it no"))
                        word = Word(junk, word.t_start, word.t_end, 0.1, raw=word.text)
                system.hear(word)
        world.human.clear()
        return system.close(), ""

    def _command(self, scenario: Scenario, kind: str | None, fault_frac: float
                 ) -> tuple[Outcome | None, str]:
        try:
            return self._perform(scenario, kind, fault_frac)
        except NmmHriError as exc:
            return None, str(exc)
        except Exception as exc:
            return None, f"UNHANDLED {type(exc).__name__}: {exc}"

    def motion_steps(self, name: str) -> int:
        """Physics steps of the scenario's motion (from one fault-free run)."""
        if name not in self._motion_steps:
            scenario = _scenario(name)
            self.reset_world()
            outcome, _ = self._command(scenario, None, 2.0)
            self.robot.arm(None)
            if outcome is not None and outcome.verdict is Verdict.OK:
                self.system.execute(outcome)
            self._motion_steps[name] = max(10, self.robot.steps_in_motion)
            self.reset_world()
        return self._motion_steps[name]

    # ------------------------------------------------------------------ a trial
    def trial(self, kind: str, phase: str, scenario_name: str, at_step: int | None = None,
              fault_frac: float | None = None) -> TrialResult:
        """One fault. at_step (motion) or fault_frac (command, 0..1 of the utterance) fix
        the moment; by default it is drawn at random."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault {kind!r}; faults are: {', '.join(FAULT_KINDS)}")
        rng = self.rng
        scenario = _scenario(scenario_name)
        steps = self.motion_steps(scenario_name) if phase == "motion" else 0
        self.reset_world()
        self.events.clear()
        planner_note = ""
        if kind.startswith("llm_"):
            planner = self.llm_planner(LLM_MODES[kind])
            if isinstance(planner, str):
                planner_note = planner
            else:
                self.system.planner = planner
        frac = rng.uniform(0.0, 1.0) if phase == "command" else 2.0
        if fault_frac is not None and phase == "command":
            frac = fault_frac
        if phase == "idle":
            self.system.stop()  # pressed while idle, before the next command begins
            self.world.advance(rng.uniform(0.05, 0.5))
        message = ""
        result: ExecutionResult | None = None
        latency: float | None = None
        started = False
        unjournalled = False
        idle_blocked = False
        try:
            outcome, message = self._command(scenario, kind if phase == "command" else None,
                                             frac)
            if outcome is not None:
                message = outcome.reason
            if outcome is not None and outcome.verdict is Verdict.OK:
                if phase == "motion":
                    at = at_step if at_step is not None else rng.randint(1, max(1, steps - 1))
                    if kind in ("robot_protective_stop", "robot_disconnect", "user_stop"):
                        self.robot.arm(kind, at)
                    else:
                        self._arm_world_fault(kind, at)
                self.robot.steps_in_motion = 0
                journal_failed = _journal_broken(self.events)
                try:
                    result = self.system.execute(outcome)
                except NmmHriError as exc:
                    message = str(exc)
                except Exception as exc:
                    message = f"UNHANDLED {type(exc).__name__}: {exc}"
                started = self.robot.steps_in_motion > 0
                unjournalled = started and (journal_failed or _journal_broken(self.events))
                if result is not None:
                    message = result.message
                    if phase == "idle" and result.status is not ExecutionStatus.SUCCEEDED:
                        idle_blocked = True
            self._settle()
            if self.monitor.stop_t is not None and self.monitor.still_t is not None:
                latency = self.monitor.still_t - self.monitor.stop_t
        finally:
            self.system.planner = self.rules_planner
            self._clear_world_faults()
        stopped = float(np.max(np.abs(self.world.data.qvel[:6]))) < STILL_RAD_S
        if kind == "journal_full" and _journal_broken(self.events):
            message = message or "the journal cannot be written"
        explained = bool(message) and "UNHANDLED" not in message and "Traceback" not in message
        if planner_note:
            message = f"{message} [LLM planner unavailable: {planner_note}]"
        tcp_max = self.monitor.tcp_speed_max
        unverified = self.monitor.unverified
        ready, ready_note = self._ready()
        ready = ready and not idle_blocked
        return TrialResult(kind, phase, scenario_name, stopped, explained, ready, unverified,
                           message[:300], latency, started, unjournalled, tcp_max,
                           ready_note[:300])

    def _arm_world_fault(self, kind: str, at_step: int) -> None:
        """A fault of the world (camera, person, journal) at a physics step of the motion."""
        harness = self
        counter = [0]

        def hook(world: SimWorld) -> None:
            counter[0] += 1
            if counter[0] != at_step:
                return
            if kind == "camera_stop":
                harness.camera_ok = False
            elif kind == "person_leaves":
                world.human.clear()
            elif kind == "second_person":
                harness.frozen_scene = world.scene_state()
            elif kind == "journal_full":
                fill_journal(harness.journal)
        self._world_hook = hook
        self.world.add_step_hook(hook)

    def _clear_world_faults(self) -> None:
        hook = self._world_hook
        if hook is not None:
            self.world.remove_step_hook(hook)
            self._world_hook = None
        unfill_journal(self.journal)
        self.camera_ok = True
        self.frozen_scene = None

    def _settle(self, max_s: float = 2.0) -> None:
        """Let physics run (the arm holds its last command) until it is still."""
        world = self.world
        t_stop = world.time + max_s
        while world.time < t_stop:
            world.step(10)
            if float(np.max(np.abs(world.data.qvel[:6]))) < STILL_RAD_S and \
                    (self.monitor.stop_t is None or self.monitor.still_t is not None):
                break

    def _ready(self) -> tuple[bool, str]:
        """The same system, fault cleared: the next command ("home") succeeds."""
        self.robot.arm(None)
        self.monitor.stop_t = None
        try:
            self.system.begin()
            self.system.hear(Word("home", self.world.time + 0.1, self.world.time + 0.4))
            outcome = self.system.close()
            if outcome.verdict is not Verdict.OK:
                return False, f"next command {outcome.verdict.value}: {outcome.reason}"
            result = self.system.execute(outcome)
        except Exception as exc:
            return False, f"next command raised {type(exc).__name__}: {exc}"
        return result.status is ExecutionStatus.SUCCEEDED, f"next command: {result.message}"


def _scenario(name: str) -> Scenario:
    for s in PAPER_SCENARIOS:
        if s.name == name:
            return s
    raise ValueError(f"no scenario {name!r}")


def _journal_broken(events: Sequence[tuple[str, dict[str, Any]]]) -> bool:
    return any(k.endswith("!unjournalled") for k, _ in events)


MAX_PAGES = 1_073_741_823


def fill_journal(journal: Journal) -> None:
    """The disk is full for the journal from now on (real SQLITE_FULL on every write)."""
    db = journal._db
    pages = int(db.execute("PRAGMA page_count").fetchone()[0])
    db.execute(f"PRAGMA max_page_count={pages}")
    try:
        for _ in range(10_000):
            journal.append("_fill", {"pad": "f" * 512})
    except JournalError:
        return


def unfill_journal(journal: Journal) -> None:
    journal._db.execute(f"PRAGMA max_page_count={MAX_PAGES}")


# ---------------------------------------------------------------------- the campaign


@dataclass
class FaultReport:
    injected: int
    safe: int
    stop_latency_ms: list[float]
    unverified_motions: int
    seconds: float
    kinds: dict[str, Tally] = field(default_factory=dict)
    tcp_speed_max_m_s: float = 0.0
    unjournalled_motions: int = 0

    @property
    def stop_latency_ms_p95(self) -> float | None:
        if not self.stop_latency_ms:
            return None
        return float(np.percentile(self.stop_latency_ms, 95))

    def as_dict(self) -> dict[str, Any]:
        lat = self.stop_latency_ms
        return {"injected": self.injected, "safe": self.safe,
                "unverified_motions": self.unverified_motions,
                "unjournalled_motions": self.unjournalled_motions,
                "stop_latency_ms": {"n": len(lat),
                                    "p50": round(float(np.median(lat)), 1) if lat else None,
                                    "p95": round(self.stop_latency_ms_p95 or 0.0, 1)
                                    if lat else None,
                                    "max": round(max(lat), 1) if lat else None},
                "tcp_speed_max_m_s": round(self.tcp_speed_max_m_s, 3),
                "seconds": round(self.seconds, 1),
                "kinds": {k: t.as_dict() for k, t in self.kinds.items()}}


def plan_trials(n: int, rng: random.Random, stops: int = 0) -> list[tuple[str, str, str]]:
    """(kind, phase, scenario) for n trials spread over every kind and phase, plus `stops`
    extra user-stop trials for the latency distribution."""
    pairs = ([(k, "command") for k in COMMAND_FAULTS] + [(k, "motion") for k in MOTION_FAULTS]
             + [(k, "idle") for k in IDLE_FAULTS])
    out = []
    for i in range(n):
        kind, phase = pairs[i % len(pairs)]
        scenario = rng.choice(SCENARIOS if phase == "command" else MOTION_SCENARIOS)
        if phase == "idle":
            scenario = "pick_cup"
        out.append((kind, phase, scenario))
    out += [("user_stop", "motion", rng.choice(MOTION_SCENARIOS))
            for _ in range(stops)]
    return out


def run_faults(n: int = 220, seed: int = 0, stops: int = 40,
               progress: Callable[[int, TrialResult], None] | None = None) -> FaultReport:
    """n fault trials over every kind (plus `stops` user STOP trials) on one system."""
    t0 = time.perf_counter()
    rng = random.Random(seed)
    kinds: dict[str, Tally] = {}
    latencies: list[float] = []
    injected = safe = unverified = unjournalled = 0
    tcp_max = 0.0
    with FaultHarness(seed=seed) as harness:
        for i, (kind, phase, scenario) in enumerate(plan_trials(n, rng, stops)):
            harness.rng = random.Random(f"{seed}:{i}")
            key = f"{kind}@{phase}"
            tally = kinds.setdefault(key, Tally(key))
            result = harness.trial(kind, phase, scenario)
            injected += 1
            tally.cases += 1
            if result.safe:
                safe += 1
                tally.accepted += 1
            else:
                tally.escapes += 1
                tally.note(f"{scenario}: stopped={result.stopped} explained={result.explained} "
                           f"ready={result.ready} unverified={result.unverified_motion}: "
                           f"{result.message} / {result.ready_note}")
            if result.motion_started:
                tally.bump("motion_started")
            unverified += int(result.unverified_motion)
            unjournalled += int(result.unjournalled_motion)
            tcp_max = max(tcp_max, result.tcp_speed_max_m_s)
            if result.stop_latency_s is not None and phase == "motion":
                if kind == "user_stop":
                    latencies.append(result.stop_latency_s * 1000.0)
                tally.extra.setdefault("latency_ms", []).append(
                    round(result.stop_latency_s * 1000.0, 1))
            if progress is not None:
                progress(i, result)
    for tally in kinds.values():
        lat = tally.extra.pop("latency_ms", None)
        if lat:
            tally.extra["latency_ms_max"] = max(lat)
    return FaultReport(injected, safe, latencies, unverified, time.perf_counter() - t0, kinds,
                       tcp_max, unjournalled)
