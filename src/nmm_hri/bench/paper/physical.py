"""Physical trials of our method: the simulated person points and speaks in the MuJoCo scene,
the verified program runs and the outcome is judged from physics; every stage is timed."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from nmm_hri.bench.paper.participants import Participant
from nmm_hri.config import SystemConfig
from nmm_hri.demo import Pointer, ScriptedSpeaker, Speaker, TruthPointer, judge, record_before
from nmm_hri.fusion import CommandFuser
from nmm_hri.messages import ExecutionStatus, Verdict, Word
from nmm_hri.pipeline import Outcome
from nmm_hri.runtime import POLL_TICK_S
from nmm_hri.session.examples import Scenario
from nmm_hri.sim.world import SimWorld
from nmm_hri.system import build_system


@dataclass
class PhysicalResult:
    task: str
    group: str
    seed: int
    verdict: str
    reason: str
    executed: str
    success: bool
    interaction_s: float
    latency_ms: dict[str, float] = field(default_factory=dict)
    checks: list[str] = field(default_factory=list)


def _offset_m(p: Participant, rng: np.random.Generator) -> tuple[float, float, float]:
    # the systematic angular offset, as metres at the target ~1 m from the seated user
    r = math.tan(math.radians(p.offset_deg)) * 1.0
    phase = rng.uniform(0, 2 * math.pi)
    return (r * math.cos(phase), r * math.sin(phase), 0.0)


def run_physical_trial(task: Scenario, seed: int, p: Participant,
                       speaker: Speaker | None = None,
                       pointer: Pointer | None = None) -> PhysicalResult:
    """One trial; speaker and pointer default to scripted words and the simulated forearm
    (the demo's AsrSpeaker and PerceivedPointer run the real ASR and pose model)."""
    rng = np.random.default_rng(seed)
    speaker = speaker or ScriptedSpeaker(word_s=p.word_s)
    world = SimWorld("random", seed=seed)
    try:
        system = build_system(SystemConfig(), world=world)
        if task.holding:
            from nmm_hri.demo import _setup_holding

            try:
                _setup_holding(system, task.holding)
            except RuntimeError as exc:
                return PhysicalResult(task.name, task.kind, seed, "setup", str(exc), "", False,
                                      math.nan)
        before = record_before(world, system.holding())
        scene = system.begin()
        offset = _offset_m(p, rng) if not p.feedback else (0.0, 0.0, 0.0)
        t = world.time + 0.3
        t_first = t
        words: list[Word] = []
        for text, target in task.script:
            heard, duration = speaker.say(text, t, scene)
            obj = scene.get(target) if target else None
            if obj is not None:
                world.human.point_at(obj.position, max(0.0, t - p.onset_lead_s),
                                     max(duration, p.dwell_s) + 0.3, raise_s=0.45,
                                     lower_s=0.45, offset_m=offset, noise_m=0.01)
            words.extend(heard)
            t += duration + p.pause_s
        words.sort(key=lambda w: w.t_start)
        speech_end = max((w.t_end for w in words), default=t)
        fuser = CommandFuser(scene.objects, config=system.fusion_config)
        pointer = pointer or TruthPointer()
        # as the runtime runs: rays as the camera sees them, each word once it has ended,
        # and the fuser polled on every tick until a word or a pause closes the command
        lat: dict[str, float] = {}
        frame_s, next_frame = 1.0 / pointer.rate_hz, world.time
        pending = list(words)
        t_close: float | None = None
        give_up = speech_end + system.fusion_config.pause_s + 2 * POLL_TICK_S
        while t_close is None and world.time <= give_up:
            world.advance(POLL_TICK_S)
            if world.time >= next_frame:
                pointer.watch(world, fuser.add_ray)
                next_frame += frame_s
            while pending and pending[0].t_end <= world.time:
                fuser.poll(pending[0].t_start)
                fuser.add_word(pending.pop(0))
            # the speech clock: voice activity shows a word being spoken before its text is
            # known, so there is no silence after the start of a word in progress
            now = min(world.time, pending[0].t_start) if pending else world.time
            t0 = time.perf_counter()
            if fuser.poll(now) is not None:
                t_close = world.time
                sequence = fuser.finish()
                lat["fusion"] = (time.perf_counter() - t0) * 1000
        if t_close is None:  # no pause closes it (not complete): end of input
            for w in pending:
                fuser.add_word(w)
            t0 = time.perf_counter()
            sequence = fuser.finish()
            lat["fusion"] = (time.perf_counter() - t0) * 1000
            t_close = world.time
        # settle the arm's pointing on the clock as before (the human lowers the arm)
        while world.time < speech_end + 0.5:
            world.advance(frame_s)
        t0 = time.perf_counter()
        plan = system.planner.plan(sequence, scene) if sequence.status.value == "complete" \
            else None
        lat["planning"] = (time.perf_counter() - t0) * 1000
        outcome: Outcome | None = None
        if plan is not None and plan.program is not None:
            t0 = time.perf_counter()
            adjusted = system.slow_near_hands(plan.program, scene)
            report, verified = system.verifier.verify(adjusted, scene)
            lat["verification"] = (time.perf_counter() - t0) * 1000
            outcome = Outcome(sequence, plan.intention, adjusted, report, verified,
                              report.verdict, report.reason, system.planner.name)
        # the silence the fuser waited for after the last word, on the session clock
        lat["end_of_utterance"] = max(0.0, t_close - speech_end) * 1000
        world.human.clear()
        if outcome is None or outcome.verdict is not Verdict.OK:
            reason = outcome.reason if outcome else (plan.reason if plan else sequence.reason)
            return PhysicalResult(task.name, task.kind, seed,
                                  outcome.verdict.value if outcome else "clarify", reason,
                                  "not run", False, math.nan, lat)
        program = [c.as_dict() for c in outcome.program.steps] if outcome.program else []
        t0 = time.perf_counter()
        result = system.execute(outcome)
        # the runtime's and the executor's work before the robot got its first motion
        first = system.executor.first_motion_t
        if first is not None:
            lat["to_first_motion"] = (first - t0) * 1000
        interaction = (speech_end - t_first) + sum(lat.values()) / 1000
        ok = result.status is ExecutionStatus.SUCCEEDED
        checks: list[str] = []
        if ok:
            j = judge(world, program, before)
            ok, checks = j.ok, j.checks
        chosen = [s.object_id for s in sequence.subcommands]
        if chosen != list(task.expect_objects):
            ok = False
            checks.append(f"FAIL chose {chosen}, meant {list(task.expect_objects)}")
        return PhysicalResult(task.name, task.kind, seed, "ok", outcome.reason,
                              result.message, ok, interaction, lat, checks)
    finally:
        world.close()
