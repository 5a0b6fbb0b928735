"""Physical trials of our method: the simulated person points and speaks in the MuJoCo scene,
the verified program runs and the outcome is judged from physics; every stage is timed."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from nmm_hri.bench.paper.participants import Participant
from nmm_hri.demo import Pointer, ScriptedSpeaker, Speaker, TruthPointer, judge, record_before
from nmm_hri.fusion import CommandFuser
from nmm_hri.messages import ExecutionStatus, Verdict, Word
from nmm_hri.pipeline import Outcome
from nmm_hri.runtime import InteractionSystem
from nmm_hri.session.examples import Scenario
from nmm_hri.sim.world import SimWorld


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
        system = InteractionSystem(world)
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
        speech_end = t - p.pause_s
        fuser = CommandFuser(scene.objects)
        pointer = pointer or TruthPointer()
        while world.time < speech_end + 0.5:
            world.advance(1.0 / pointer.rate_hz)
            pointer.watch(world, fuser.add_ray)
        for w in sorted(words, key=lambda w: w.t_start):
            fuser.add_word(w)
        lat: dict[str, float] = {}
        t0 = time.perf_counter()
        sequence = fuser.finish()
        lat["fusion"] = (time.perf_counter() - t0) * 1000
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
        closing_s = 1.5 if sequence.closed_by in ("pause", "end") else 0.0
        lat["end_of_utterance"] = closing_s * 1000
        world.human.clear()
        if outcome is None or outcome.verdict is not Verdict.OK:
            reason = outcome.reason if outcome else (plan.reason if plan else sequence.reason)
            return PhysicalResult(task.name, task.kind, seed,
                                  outcome.verdict.value if outcome else "clarify", reason,
                                  "not run", False, math.nan, lat)
        interaction = (speech_end - t_first) + sum(lat.values()) / 1000
        program = [c.as_dict() for c in outcome.program.steps] if outcome.program else []
        result = system.execute(outcome)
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
