"""`nmm-hri demo`: the paper's scenarios, performed in the simulated scene.

For each scenario the simulated person says the scripted utterance while pointing at the
objects it names; the words and pointing rays go through the live pipeline (fusion,
planning, verification), the verified program runs physically, and the outcome is judged
from the physics. Prints a table, writes a JSON log, a journal and a video.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from nmm_hri.journal import Journal
from nmm_hri.messages import ExecutionStatus, PointingRay, SceneState, Verdict, Word
from nmm_hri.planning.base import Planner
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.progress import Bar
from nmm_hri.runtime import InteractionSystem, Stages
from nmm_hri.session.examples import PAPER_SCENARIOS, Scenario
from nmm_hri.sim.world import SimWorld
from nmm_hri.system import active_config, build_system, make_planner

RAY_RATE_HZ = 30.0


# ---------------------------------------------------------------------- speech stage
class Speaker(Protocol):
    name: str

    def say(self, text: str, t_start: float, scene: SceneState) -> tuple[list[Word], float]:
        """The words heard for a fragment spoken at t_start, and its duration (s)."""
        ...


class ScriptedSpeaker:
    """Words at scripted times (no audio): `--speech text`, and the fallback when no ASR
    is installed (best_speaker then names the reason)."""

    name = "scripted text (--speech text: no audio, no ASR)"

    def __init__(self, word_s: float = 0.32, gap_s: float = 0.08) -> None:
        self.word_s, self.gap_s = word_s, gap_s

    def say(self, text: str, t_start: float, scene: SceneState) -> tuple[list[Word], float]:
        words, t = [], t_start
        for token in text.split():
            words.append(Word(token, t, t + self.word_s))
            t += self.word_s + self.gap_s
        return words, t - t_start


class AsrSpeaker:
    """The simulated user's voice (a real synthesiser) recognised by the real ASR."""

    def __init__(self, voice: str = "piper", backend: str = "default") -> None:
        from nmm_hri.speech.audio import SAMPLE_RATE_HZ, SimulatedUtterance
        from nmm_hri.speech.context import SpeechContext
        from nmm_hri.speech.stream import recognise_samples

        self._utterance, self._context, self._recognise = (SimulatedUtterance, SpeechContext,
                                                           recognise_samples)
        self._rate_hz = SAMPLE_RATE_HZ
        self.voice, self.backend = voice, backend
        self.name = f"{voice} voice -> {backend} ASR"

    def say(self, text: str, t_start: float, scene: SceneState) -> tuple[list[Word], float]:
        utterance = self._utterance(text, t_start=t_start, voice=self.voice, lead_s=0.0,
                                    tail_s=0.3)
        samples, _ = utterance.render()
        context = self._context.make({o.cls for o in scene.objects},
                                     {o.colour for o in scene.objects})
        words, _ = self._recognise(samples, t_start, self.backend, context)
        return list(words), len(samples) / self._rate_hz


def best_speaker(speech: str = "auto") -> Speaker:
    """The real ASR on a synthesised voice when the speech extra is installed."""
    if speech == "text":
        return ScriptedSpeaker()
    try:
        speaker: Speaker = AsrSpeaker()
        speaker.say("home", 0.0, SceneState(()))  # load the models once, fail early
    except Exception as exc:  # no speech extra, or a model that does not load
        if speech == "asr":
            raise
        fallback = ScriptedSpeaker()
        fallback.name = f"scripted text (ASR unavailable: {exc})"
        return fallback
    return speaker


# ---------------------------------------------------------------------- physical judges
@dataclass
class Judgement:
    ok: bool
    checks: list[str] = field(default_factory=list)


def _xy(world: SimWorld, object_id: str) -> npt.NDArray[np.float64]:
    return world.object_pose(object_id)[0][:2].copy()


def judge(world: SimWorld, program: Sequence[dict[str, Any]], before: dict[str, Any]
          ) -> Judgement:
    """Check the program's physical effects in the simulator after it ran."""
    checks: list[str] = []
    ok = True

    def check(cond: bool, text: str) -> None:
        nonlocal ok
        ok = ok and cond
        checks.append(("ok   " if cond else "FAIL ") + text)

    held: str | None = before["holding"]
    for step in program:
        skill = step["skill"]
        if skill == "pick":
            held = step["object"]
        elif skill == "pour":
            target = step["target"]
            source = held or ""
            moved = world.points_inside(target, world.water_positions(source)) \
                if source in world.water else 0
            total = len(world.water.get(source, []))
            check(moved > 0, f"{moved}/{total} water spheres from {source} landed in {target}")
        elif skill == "place" and held:
            target = step["target"]
            d = float(np.linalg.norm(_xy(world, held) - _xy(world, target)))
            check(d < 0.06 and world.upright(held),
                  f"{held} is on/in {target} ({d * 100:.1f} cm off centre), upright")
            held = None
        elif skill == "throw" and held:
            centre = world.object_pose(held)[0][None, :]
            inside = world.points_inside(step["bin"], centre) > 0
            check(inside, f"{held} is in the bin")
            held = None
        elif skill == "push":
            obj = step["object"]
            d = float(np.linalg.norm(_xy(world, obj) - before["xy"][obj]))
            check(d > 0.03, f"{obj} was pushed {d * 100:.1f} cm")
        elif skill == "wipe" and held:
            travelled = before.get("towel_path", 0.0)
            check(travelled > 0.15, f"the towel travelled {travelled:.2f} m over the table")
        elif skill in ("put_down", "hand_over") and held:
            check(world.upright(held) and world.held_object() != held,
                  f"{held} was set down upright")
            held = None
        elif skill == "home":
            q = world.data.qpos[:6]
            from nmm_hri.robot.kinematics import Q_HOME

            err = float(np.max(np.abs(np.asarray(q) - np.asarray(Q_HOME))))
            check(err < 0.05, f"the arm is home (max joint error {err:.3f} rad)")
    if held is not None:
        check(world.held_object() == held, f"{held} is still held")
    return Judgement(ok, checks)


def record_before(world: SimWorld, holding: str | None) -> dict[str, Any]:
    """What the judges compare against: positions now, what is held, and from now on the
    distance the towel travels (a frame hook; cleared with world.clear_frame_hooks())."""
    before: dict[str, Any] = {
        "holding": holding,
        "xy": {oid: _xy(world, oid) for oid in world.objects},
        "towel_path": 0.0,
    }
    if "towel" in world.objects:
        last = [_xy(world, "towel")]

        def track(w: SimWorld) -> None:
            p = _xy(w, "towel")
            before["towel_path"] += float(np.linalg.norm(p - last[0]))
            last[0] = p

        world.add_frame_hook(track, 0.05)
    return before


# ---------------------------------------------------------------------- one scenario
@dataclass
class ScenarioResult:
    name: str
    said: str
    chosen: list[str | None]
    program: list[dict[str, Any]]
    verdict: str
    reason: str
    execution: str
    judged_ok: bool
    checks: list[str]
    interaction_s: float  # from the first word to the robot's first motion (session time)
    wall_s: float
    expected_ok: bool


class Pointer(Protocol):
    """Where the pointing rays come from while the person speaks."""

    name: str
    rate_hz: float

    def watch(self, world: SimWorld, see: Callable[[PointingRay], None]) -> None:
        """Look at the world now; give each pointing ray found to see()."""
        ...


class TruthPointer:
    name = "simulator truth (forearm of the simulated person)"
    rate_hz = RAY_RATE_HZ

    def watch(self, world: SimWorld, see: Callable[[PointingRay], None]) -> None:
        see(world.pointing_ray())


class PerceivedPointer:
    """MediaPipe pose on the rendered camera frames, lifted to 3D from the depth."""

    rate_hz = 10.0

    def __init__(self) -> None:
        from nmm_hri.perception.integration import FrameRaySource
        from nmm_hri.perception.pipeline import Perception, PerceptionConfig

        # only the arm is needed here: the table is segmented rarely
        self.source = FrameRaySource(perception=Perception(PerceptionConfig(
            objects_every_n=1000)))
        self.name = "perception (MediaPipe pose on rendered RGB-D frames)"

    def watch(self, world: SimWorld, see: Callable[[PointingRay], None]) -> None:
        self.source.sink = see
        self.source.push_world(world)


def best_pointer(pointing: str = "auto") -> Pointer:
    if pointing == "truth":
        return TruthPointer()
    try:
        return PerceivedPointer()
    except Exception as exc:  # no vision extra
        if pointing == "perception":
            raise
        fallback = TruthPointer()
        fallback.name = f"simulator truth (perception unavailable: {exc})"
        return fallback


def perform(system: InteractionSystem, scenario: Scenario, speaker: Speaker,
            pointer: Pointer | None = None) -> tuple[Any, float]:
    """The person says the script and points; returns (outcome, time of the first word)."""
    world = system.world
    scene = system.begin()
    t = world.time + 0.3
    first_word_t = t
    all_words: list[Word] = []
    for text, target in scenario.script:
        words, duration = speaker.say(text, t, scene)
        if target is not None:
            obj = scene.get(target)
            if obj is not None:
                # raise the arm just before the fragment, hold through it, then lower
                world.human.point_at(obj.position, max(0.0, t - 0.6), duration + 0.6,
                                     raise_s=0.5, lower_s=0.5)
        all_words.extend(words)
        t += duration + 0.35
    end = t + 0.8
    # run the world clock through the utterance, watching the arm at the pointer's rate
    pointer = pointer or TruthPointer()
    while world.time < end:
        world.advance(1.0 / pointer.rate_hz)
        pointer.watch(world, system.see)
    for word in sorted(all_words, key=lambda w: w.t_start):
        system.hear(word)
    outcome = system.close()
    world.human.clear()
    return outcome, first_word_t


def run_scenario(scenario: Scenario, speaker: Speaker, journal: Journal | None,
                 frames: list[npt.NDArray[np.uint8]] | None, seed: int = 0,
                 planner: Planner | None = None, pointer: Pointer | None = None
                 ) -> ScenarioResult:
    wall0 = time.perf_counter()
    world = SimWorld("default", seed=seed)
    system = build_system(active_config(), world=world, journal=journal, planner=planner)
    system.stages = Stages(speech=speaker.name, planner=system.planner.name)
    if frames is not None:
        world.add_frame_hook(lambda w: frames.append(_video_frame(w, scenario.name)), 0.25)
    if scenario.holding:
        _setup_holding(system, scenario.holding)
    before = record_before(world, system.holding())
    outcome, t_first = perform(system, scenario, speaker, pointer)
    result_json = outcome.to_json()
    program = result_json["program"] or []
    execution, judged, checks = "not run", False, []
    interaction = float("nan")
    if outcome.verdict is Verdict.OK:
        t_motion = world.time
        interaction = t_motion - t_first
        result = system.execute(outcome)
        execution = f"{result.status.value}: {result.message}"
        if result.status is ExecutionStatus.SUCCEEDED:
            j = judge(world, program, before)
            judged, checks = j.ok, j.checks
        else:
            checks = [f"FAIL execution {execution}"]
    world.clear_frame_hooks()
    world.close()
    expected_ok = (outcome.verdict.value == scenario.expect_verdict and
                   [s["skill"] for s in program] == list(scenario.expect_skills))
    return ScenarioResult(
        name=scenario.name, said=" ".join(result_json["transcript"]),
        chosen=[s["object"] for s in result_json["sequence"]], program=program,
        verdict=outcome.verdict.value, reason=outcome.reason, execution=execution,
        judged_ok=judged, checks=checks, interaction_s=interaction,
        wall_s=time.perf_counter() - wall0, expected_ok=expected_ok,
    )


def _setup_holding(system: InteractionSystem, object_id: str) -> None:
    """Put object_id in the gripper before the scenario (a verified pick, journalled)."""
    from nmm_hri.messages import ActionProgram, SkillCall

    scene = system.scene()
    report, verified = system.verifier.verify(
        ActionProgram((SkillCall("pick", (("object", object_id),)),), source="setup"), scene)
    if verified is None:
        raise RuntimeError(f"scenario set-up: cannot pick {object_id}: {report.reason}")
    system.executor.run(verified, scene)


def _video_frame(world: SimWorld, label: str) -> npt.NDArray[np.uint8]:
    from PIL import Image, ImageDraw

    side = world.render_side(320, 240)
    cam = world.render_camera_rgb(320, 240)
    image = Image.fromarray(np.concatenate([cam, side], axis=1))
    ImageDraw.Draw(image).text((6, 4), f"{label}  t={world.time:5.1f}s", fill=(255, 255, 255))
    return np.asarray(image)


# ---------------------------------------------------------------------- the demo
def _table(results: Sequence[ScenarioResult]) -> str:
    lines = [f"{'scenario':<24} {'said':<58} {'objects':<30} {'program':<40} "
             f"{'outcome':<8} {'time':>6}"]
    for r in results:
        prog = " ".join(s["skill"] for s in r.program) or "-"
        objs = ",".join(o or "-" for o in r.chosen) or "-"
        outcome = "ok" if r.judged_ok else ("FAIL" if r.verdict == "ok" else r.verdict)
        lines.append(f"{r.name:<24} {r.said[:57]:<58} {objs[:29]:<30} {prog[:39]:<40} "
                     f"{outcome:<8} {r.wall_s:5.1f}s")
    return "\n".join(lines)


def make_demo_planner(name: str) -> Planner:
    """rules, or local (the bundled language model); auto: local when llama.cpp is there."""
    if name == "rules":
        return RulePlanner()
    try:
        return make_planner("local", active_config().data, cache_dir=".cache/llm")
    except Exception as exc:
        if name == "local":
            raise
        print(f"   planner: rules (the local model is unavailable: {exc})")
        return RulePlanner()


def run_demo(out: Path, scenarios: Sequence[str] | None = None, video: bool = True,
             speech: str = "auto", planner: str = "auto", pointing: str = "auto") -> bool:
    out.mkdir(parents=True, exist_ok=True)
    chosen = [s for s in PAPER_SCENARIOS if not scenarios or s.name in scenarios]
    if scenarios and len(chosen) != len(set(scenarios)):
        known = ", ".join(s.name for s in PAPER_SCENARIOS)
        raise SystemExit(f"unknown scenario; scenarios are: {known}")
    speaker = best_speaker(speech)
    chosen_planner = make_demo_planner(planner)
    pointer = best_pointer(pointing)
    journal_path = out / "journal.db"
    journal_path.unlink(missing_ok=True)
    results: list[ScenarioResult] = []
    frames: list[npt.NDArray[np.uint8]] | None = [] if video else None
    t0 = time.perf_counter()
    with Journal(journal_path) as journal:
        scenario_bar = Bar(chosen, desc="demo", unit="scenario")
        for scenario in scenario_bar:
            scenario_bar.write(f"-- {scenario.name}: {scenario.description}")
            r = run_scenario(scenario, speaker, journal, frames, planner=chosen_planner,
                             pointer=pointer)
            results.append(r)
            for line in r.checks:
                scenario_bar.write(f"   {line}")
            if r.verdict != "ok":
                scenario_bar.write(f"   {r.verdict}: {r.reason}")
    total = time.perf_counter() - t0
    print()
    print(_table(results))
    passed = sum(r.judged_ok and r.expected_ok for r in results)
    print(f"\n{passed}/{len(results)} scenarios succeeded (checked from physics) "
          f"in {total:.0f} s\n  speech: {speaker.name}\n  pointing: {pointer.name}\n"
          f"  planner: {chosen_planner.name}\n  scene objects: simulator truth")
    log = {
        "stages": {"speech": speaker.name, "scene": "simulator truth",
                   "pointing": pointer.name, "planner": chosen_planner.name},
        "total_wall_s": round(total, 1),
        "scenarios": [r.__dict__ for r in results],
    }
    (out / "demo.json").write_text(json.dumps(log, indent=2, default=str))
    if frames:
        print(f"video: {_write_video(frames, out / 'demo')}")
    print(f"log: {out / 'demo.json'}, journal: {journal_path}")
    return passed == len(results)


def _write_video(frames: list[npt.NDArray[np.uint8]], stem: Path, fps: float = 4.0) -> Path:
    """MP4 through ffmpeg when it is installed (small), else an animated GIF."""
    import shutil
    import subprocess

    h, w, _ = frames[0].shape
    if shutil.which("ffmpeg"):
        path = stem.with_suffix(".mp4")
        cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p",
               "-vcodec", "libx264", "-crf", "28", str(path)]
        proc = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames),
                              capture_output=True, check=False)
        if proc.returncode == 0:
            return path
    from PIL import Image

    path = stem.with_suffix(".gif")
    images = [Image.fromarray(f) for f in frames[::2]]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(2000 / fps),
                   loop=0, optimize=True)
    return path
