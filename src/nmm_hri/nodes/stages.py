"""The pipeline's stages as Zenoh nodes, one process each (``nmm-hri node <stage>``).

sensors -> speech -> fusion(+planning) -> execution, sensors -> perception -> fusion, and
the ui watching all of it. Each node announces a liveliness token; every node watches the
others and reports one that disappears. The execution node stops the robot at once when
a stage it depends on for a stop (by default ui and speech) disappears mid-command, when
the ui publishes a stop, or when the word "stop" is heard.

A recorded session (``examples/*.json``) is a sensor source: the sensors node replays its
scene, words, rays, skeletons and taps in time order (``rate`` 1 = real time, 0 = as fast
as possible) and ends each replay with an end-of-stream marker carrying a run id. Speech
and perception forward recorded words and pointing; live microphones and cameras plug in
through the ``transcribe`` and ``perceive`` hooks.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from nmm_hri.config import SystemConfig
from nmm_hri.messages import (
    ActionProgram,
    AudioChunk,
    ExecutionStatus,
    PointingRay,
    RGBDFrame,
    SceneState,
    Skeleton,
    SkillCall,
    Verdict,
    Word,
)
from nmm_hri.nodes.bus import Bus, Meta
from nmm_hri.nodes.codec import result_to_dict, scene_from_dict, scene_to_dict


def _log(stage: str, text: str) -> None:
    print(f"[{stage}] {text}", file=sys.stderr, flush=True)


class Node:
    """A stage process: set up subscriptions, announce itself, watch the others."""

    stage = "node"

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.keys = bus.keys
        self.peers: dict[str, bool] = {}
        self.quit = threading.Event()
        self.lock = threading.RLock()

    def setup(self) -> None:
        """Declare subscriptions."""

    def start(self) -> Node:
        self.setup()
        self.bus.watch_stages(self._on_stage)
        self.bus.announce()
        return self

    def _on_stage(self, stage: str, alive: bool) -> None:
        was = self.peers.get(stage)
        self.peers[stage] = alive
        if was and not alive and stage != self.stage:
            _log(self.stage, f"lost the {stage} node")
            self.on_lost(stage)

    def on_lost(self, stage: str) -> None:
        self.bus.report(f"the {stage} node is gone", lost=stage)

    def wait_for(self, stages: Sequence[str], timeout_s: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(self.peers.get(s) for s in stages):
                return True
            time.sleep(0.02)
        return False

    def run_forever(self) -> None:
        self.quit.wait()

    def close(self) -> None:
        self.quit.set()
        self.bus.close()


# --------------------------------------------------------------------------- sensors


def session_items(path: str | Path) -> tuple[SceneState, list[tuple[float, str, Any]], str]:
    """A recorded session as (scene, time-ordered (t, kind, message) items, description)."""
    from nmm_hri.session import load_session

    s = load_session(path)
    items: list[tuple[float, str, Any]] = []
    items += [(w.t_end, "word", w) for w in s.words]
    items += [(r.t, "ray", r) for r in s.rays]
    items += [(k.t, "skeleton", k) for k in s.skeletons]
    items += [(t, "tap", {"type": "tap", "t": t, "object": obj}) for t, obj in s.taps]
    order = {"tap": 0, "ray": 1, "skeleton": 1, "word": 2}
    items.sort(key=lambda it: (it[0], order[it[1]]))
    return s.scene, items, s.model.description


class SensorsNode(Node):
    """Replays recorded sessions (live cameras/microphones: ``run_live``)."""

    stage = "sensors"

    def __init__(self, bus: Bus, *, session: str | None = None, rate: float = 0.0,
                 wait_for: Sequence[str] = ("speech", "perception", "fusion", "execution"),
                 ) -> None:
        super().__init__(bus)
        self.session, self.rate, self.wait_stages = session, rate, tuple(wait_for)
        self._runs = 0

    def setup(self) -> None:
        self.bus.subscribe(self.keys.replay_request, self._on_request)

    def _on_request(self, msg: dict[str, Any], meta: Meta) -> None:
        threading.Thread(target=self.replay, args=(msg["session"], msg.get("run")),
                         kwargs={"rate": msg.get("rate", self.rate)}, daemon=True).start()

    def run_forever(self) -> None:
        if self.session:
            if not self.wait_for(self.wait_stages):
                _log(self.stage, f"gave up waiting for {self.wait_stages}; replaying anyway")
            self.replay(self.session)
        super().run_forever()

    def replay(self, path: str, run: int | None = None, *, rate: float | None = None) -> int:
        rate = self.rate if rate is None else rate
        with self.lock:
            self._runs += 1
            run = run if run is not None else self._runs
            scene, items, description = session_items(path)
            k = self.keys
            self.bus.publish(k.replay_scene, {"type": "replay_begin", "run": run,
                                              "scene": scene_to_dict(scene),
                                              "description": description})
            t0 = time.perf_counter()
            for t, kind, msg in items:
                if rate > 0:
                    delay = t / rate - (time.perf_counter() - t0)
                    if delay > 0:
                        time.sleep(delay)
                key = {"word": k.replay_words, "ray": k.replay_rays,
                       "skeleton": k.replay_skeletons, "tap": k.replay_taps}[kind]
                self.bus.publish(key, msg)
            self.bus.publish(k.eos, {"type": "eos", "run": run, "t_sent": time.perf_counter()})
        _log(self.stage, f"replayed run {run}: {Path(path).name} ({len(items)} items)")
        return run

    def run_live(self, camera: Any = None, microphone: Any = None) -> None:
        """Publish frames and audio from live devices until quit (one thread each)."""
        def frames() -> None:
            with camera:
                while not self.quit.is_set():
                    self.bus.publish(self.keys.rgbd(), camera.read())

        def audio() -> None:
            with microphone:
                while not self.quit.is_set():
                    self.bus.publish(self.keys.audio(), microphone.read())

        for target, dev in ((frames, camera), (audio, microphone)):
            if dev is not None:
                threading.Thread(target=target, daemon=True).start()


# --------------------------------------------------------------------------- speech


Transcriber = Callable[[AudioChunk], Sequence[Word]]


class SpeechNode(Node):
    """Words out: recorded words forwarded; live audio through ``transcribe`` (a streaming
    ASR that returns the words it has finished for each chunk)."""

    stage = "speech"

    def __init__(self, bus: Bus, *, transcribe: Transcriber | None = None) -> None:
        super().__init__(bus)
        self.transcribe = transcribe
        self._warned = False

    def setup(self) -> None:
        k = self.keys
        self.bus.route(k.replay_all, [
            (k.replay_scene, lambda b, m: self.bus.publish(
                k.speech_begin, {"type": "begin", "run": b.get("run")}, m.origin)),
            (k.replay_words, lambda w, m: self.bus.publish(k.words, w, m.origin)),
            (k.eos, lambda e, m: self.bus.publish(k.speech_eos, e, m.origin))])
        self.bus.subscribe(k.audio("*"), self._on_audio)

    def _on_audio(self, chunk: AudioChunk, meta: Meta) -> None:
        if self.transcribe is None:
            if not self._warned:
                self._warned = True
                self.bus.report("audio arrives but this speech node has no recogniser")
            return
        for word in self.transcribe(chunk):
            self.bus.publish(self.keys.words, word, meta.origin)
        end = chunk.t + len(chunk.samples) / chunk.sample_rate_hz
        self.bus.publish(self.keys.speech_clock, {"type": "clock", "t": end}, meta.origin)


# --------------------------------------------------------------------------- perception


Perceiver = Callable[[RGBDFrame], tuple[SceneState | None, Skeleton | None]]


class PerceptionNode(Node):
    """Scene and pointing out: recorded ones forwarded; live frames through ``perceive``."""

    stage = "perception"

    def __init__(self, bus: Bus, *, perceive: Perceiver | None = None) -> None:
        super().__init__(bus)
        self.perceive = perceive
        self._warned = False

    def setup(self) -> None:
        k = self.keys
        self.bus.route(k.replay_all, [
            (k.replay_scene, lambda s, m: self.bus.publish(k.scene, s, m.origin)),
            (k.replay_rays, self._pointing),
            (k.replay_skeletons, self._pointing),
            (k.replay_taps, lambda t, m: self.bus.publish(k.perception_taps, t, m.origin)),
            (k.eos, lambda e, m: self.bus.publish(k.perception_eos, e, m.origin))])
        self.bus.subscribe(k.rgbd("*"), self._on_frame)

    def _pointing(self, msg: PointingRay | Skeleton, meta: Meta) -> None:
        key = self.keys.rays if isinstance(msg, PointingRay) else self.keys.skeletons
        self.bus.publish(key, msg, meta.origin)

    def _on_frame(self, frame: RGBDFrame, meta: Meta) -> None:
        if self.perceive is None:
            if not self._warned:
                self._warned = True
                self.bus.report("frames arrive but this perception node has no perceiver")
            return
        scene, skeleton = self.perceive(frame)
        if scene is not None:
            self.bus.publish(self.keys.scene, {"type": "scene", "run": None,
                                               "scene": scene_to_dict(scene)})
        if skeleton is not None:
            self.bus.publish(self.keys.skeletons, skeleton)
        self.bus.publish(self.keys.clock, {"type": "clock", "t": frame.t})


# --------------------------------------------------------------------------- fusion


class FusionNode(Node):
    """Streaming fusion, planning and verification; publishes each command's outcome.

    A word is fused only once pointing up to its end has arrived, a pronoun once pointing
    up to ``t_end + lag_s`` has (the arm lags speech; the gesture's hold counts; the two
    paths reach this node by different routes), or at end of stream. Words keep their
    order, so a held pronoun holds the words after it."""

    stage = "fusion"

    def __init__(self, bus: Bus, *, planner: Any = None) -> None:
        super().__init__(bus)
        from nmm_hri.fusion import FusionConfig

        self.planner = planner
        cfg = FusionConfig()
        self.lag_s = cfg.ray_window_after_s + cfg.hold_extend_s
        self.pause_margin_s = 0.5
        self.speech_run: Any = None
        self.early: list[tuple[Any, Callable[[Any, Meta], None], Any, Meta]] = []
        self.finished_runs: deque[Any] = deque(maxlen=100)
        self.next_scene: SceneState | None = None
        self._reset(None, None)

    def _reset(self, run: Any, scene: SceneState | None) -> None:
        from nmm_hri.fusion.fuser import CommandFuser

        self.run = run
        self.scene = scene
        self.fuser = (CommandFuser(scene.objects, holding=scene.holding) if scene is not None
                      else None)
        self.pending: deque[Word] = deque()
        self.watermark = float("-inf")
        self.eos: dict[str, dict[str, Any]] = {}
        self.done = scene is None
        self.last_word_t: float | None = None
        self.origin = 0.0  # origin time of the newest input fused (see Bus.publish)
        self.speech_clock = float("-inf")  # speech has heard everything up to here

    def setup(self) -> None:
        k = self.keys
        # one routed subscriber per path keeps each path in order (see Bus.route)
        self.bus.route(k.perception_all, [
            (k.scene, self._on_scene),
            (k.rays, self._on_pointing),
            (k.skeletons, self._on_pointing),
            (k.clock, self._on_clock),
            (k.perception_taps, self._on_tap),
            (k.perception_eos, lambda e, m: self._on_eos("perception", e, m))])
        self.bus.route(k.speech_all, [
            (k.speech_begin, self._on_speech_begin),
            (k.words, self._speech(self._on_word)),
            (k.speech_clock, self._speech(self._on_speech_clock)),
            (k.speech_eos, self._speech(lambda e, m: self._on_eos("speech", e, m)))])
        self.bus.subscribe(k.taps, self._on_tap)

    # The speech path and the perception path race: words of a new replay can arrive
    # before its scene. Speech-path messages carry the run they belong to (from the last
    # speech/begin); those of a run whose scene has not arrived yet wait in `early`.
    def _on_speech_begin(self, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            self.speech_run = msg.get("run")

    def _speech(self, handler: Callable[[Any, Meta], None]) -> Callable[[Any, Meta], None]:
        def guarded(msg: Any, meta: Meta) -> None:
            with self.lock:
                run = self.speech_run
                if run is not None and run != self.run:
                    if run not in self.finished_runs:
                        self.early.append((run, handler, msg, meta))
                    return
            handler(msg, meta)
        return guarded

    def _on_scene(self, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            scene = scene_from_dict(msg["scene"])
            run = msg.get("run")
            if run is None and self.fuser is not None and not self.done and \
                    self.last_word_t is not None:
                self.next_scene = scene  # live update mid-command: used by the next one
                return
            self._reset(run, scene)
            self.origin = meta.origin
            waiting = [e for e in self.early if e[0] == run]
            self.early = [e for e in self.early if e[0] != run and
                          e[0] not in self.finished_runs]
        for _, handler, m, mt in waiting:
            handler(m, mt)

    def _on_word(self, word: Word, meta: Meta) -> None:
        with self.lock:
            if self.done and self.next_scene is not None and self.run is None:
                self._reset(None, self.next_scene)  # live: a new command starts
                self.next_scene = None
            if not self.done:
                self.speech_clock = max(self.speech_clock, word.t_end)
                self.pending.append(word)
                self.origin = max(self.origin, meta.origin)
                self._flush()

    def _on_pointing(self, msg: PointingRay | Skeleton, meta: Meta) -> None:
        with self.lock:
            if self.done or self.fuser is None:
                return
            if isinstance(msg, PointingRay):
                self.fuser.add_ray(msg)
            else:
                self.fuser.add_skeleton(msg)
            self.watermark = max(self.watermark, msg.t)
            self.origin = max(self.origin, meta.origin)
            self._flush()

    def _on_clock(self, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            self.watermark = max(self.watermark, float(msg["t"]))
            self.origin = max(self.origin, meta.origin)
            self._flush()

    def _on_speech_clock(self, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            self.speech_clock = max(self.speech_clock, float(msg["t"]))
            self._flush()

    def _on_tap(self, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            if self.fuser is not None and not self.done:
                self.fuser.add_selection(msg["object"], float(msg["t"]))

    def _on_eos(self, source: str, msg: dict[str, Any], meta: Meta) -> None:
        with self.lock:
            if msg.get("run") != self.run or self.done:
                return
            self.eos[source] = msg
            self.origin = max(self.origin, meta.origin)
            if "perception" in self.eos:
                self.watermark = float("inf")
            self._flush()
            if {"speech", "perception"} <= set(self.eos) and not self.done:
                self._finish("end")

    def _flush(self) -> None:
        fuser = self.fuser
        if fuser is None or self.done:
            return
        while self.pending and self.watermark >= self._needs(self.pending[0]):
            word = self.pending.popleft()
            fuser.poll(word.t_start)
            fuser.add_word(word)
            self.last_word_t = word.t_end
            if fuser.poll(word.t_end) is not None:
                self._finish("closed")
                return
        # a pause closes a complete command only when both paths have passed it: speech
        # has heard silence (its clock) and pointing is in (the watermark)
        now = min(self.watermark, self.speech_clock)
        if (not self.pending and self.last_word_t is not None and
                now - self.last_word_t >= fuser.pause_needed() + self.pause_margin_s
                and now != float("inf") and fuser.poll(now) is not None):
            self._finish("pause")

    def _needs(self, word: Word) -> float:
        """Pointing must be in up to this time before the word can be fused."""
        from nmm_hri.vocabulary import split_tokens

        assert self.fuser is not None
        pronouns = self.fuser.vocab.control.get("pronouns", ())
        deictic = any(t in pronouns for t in split_tokens(word.text))
        return word.t_end + (self.lag_s if deictic else 0.0)

    def _finish(self, why: str) -> None:
        from nmm_hri.pipeline import plan_and_verify

        assert self.fuser is not None and self.scene is not None
        self.done = True
        if self.run is not None:
            self.finished_runs.append(self.run)
        sequence = self.fuser.finish()
        outcome = plan_and_verify(sequence, self.scene, planner=self.planner)
        self.bus.publish(self.keys.outcome, {
            "type": "outcome", "run": self.run, "closed": why,
            "outcome": outcome.to_json(), "scene": scene_to_dict(self.scene),
            "t_origin": self.origin, "t_decided": time.perf_counter()}, self.origin)
        _log(self.stage, f"run {self.run}: {outcome.verdict.value}: {outcome.reason}")

    def on_lost(self, stage: str) -> None:
        super().on_lost(stage)
        with self.lock:
            if stage in ("speech", "perception", "sensors") and not self.done:
                self.done = True
                self.bus.report(f"command abandoned: the {stage} node disappeared before "
                                "the command was complete; nothing will move", run=self.run)


# --------------------------------------------------------------------------- execution


def program_from_json(steps: Sequence[dict[str, Any]], source: str = "wire") -> ActionProgram:
    calls = []
    for step in steps:
        args = tuple((k, tuple(v) if isinstance(v, list) else v)
                     for k, v in step.items() if k != "skill")
        calls.append(SkillCall(step["skill"], args))
    return ActionProgram(tuple(calls), source=source)


class ExecutionNode(Node):
    """Re-verifies each outcome's program and runs it on the robot.

    robot: "sim" (the simulated UR3e, a SimWorld built from the outcome's scene), "none"
    (acknowledge only: the latency benchmark), or "ur:HOST" (a real UR3e over RTDE, each
    program dry-run in the simulated twin first). require: stages whose loss mid-command
    stops the robot. pace: simulated seconds per wall second (0 = as fast as it runs).
    config: the verifier recipe and the person limits (the single process' defaults)."""

    stage = "execution"

    def __init__(self, bus: Bus, *, robot: str = "sim",
                 require: Sequence[str] = ("ui", "speech"), pace: float = 0.0,
                 state_hz: float = 10.0, config: SystemConfig | None = None) -> None:
        from nmm_hri.system import active_config, check_config, robot_choice

        super().__init__(bus)
        if robot != "none":
            robot_choice(robot)  # an unknown kind fails here, listing the kinds
        self.config = check_config(config or active_config())  # the user's, once installed
        self.robot_kind, self.require, self.pace = robot, tuple(require), pace
        self.state_hz = state_hz
        self.executor: Any = None
        self.robot: Any = None
        self.world: Any = None
        self.running_run: Any = None
        self.stop_reason: str | None = None
        self.person: Any = None  # the latest skeleton heard on the bus
        from nmm_hri.vocabulary import default_vocabulary

        self.stop_words = frozenset(default_vocabulary().control.get("stop", ("stop",)))
        self._worker: threading.Thread | None = None

    def setup(self) -> None:
        k = self.keys
        self.bus.subscribe(k.outcome, self._on_outcome)
        self.bus.subscribe(k.stop, lambda m, meta: self.halt(
            f"the {meta.stage} asked to stop" if meta.stage != "?" else "stop requested"))
        self.bus.subscribe(k.words, self._on_word)
        self.bus.subscribe(k.skeletons, self._on_skeleton)

    def _on_word(self, word: Word, meta: Meta) -> None:
        from nmm_hri.vocabulary import split_tokens

        said = [t for t in split_tokens(word.text) if t in self.stop_words]
        if said:  # every stop word of the vocabulary ("stop", "halt", "freeze")
            self.halt(f"you said {said[0]}")

    def _on_skeleton(self, skeleton: Any, meta: Meta) -> None:
        self.person = skeleton  # the latest tracked person, for the person checks

    def halt(self, reason: str) -> None:
        with self.lock:
            if self.executor is None or self.running_run is None:
                return
            self.stop_reason = self.stop_reason or reason
            self.executor.stop()
        _log(self.stage, f"stopping the robot: {reason}")

    def on_lost(self, stage: str) -> None:
        super().on_lost(stage)
        if stage in self.require:
            self.halt(f"the {stage} node disappeared mid-command")

    def _result(self, run: Any, status: str, message: str, **extra: Any) -> None:
        self.bus.publish(self.keys.result, {"type": "result", "run": run, "status": status,
                                            "message": message, **extra})

    def _on_outcome(self, msg: dict[str, Any], meta: Meta) -> None:
        received = time.perf_counter()
        t_origin = msg.get("t_origin")
        timing = {"pipeline_latency_s": (received - t_origin) if t_origin else None,
                  "hop_s": received - meta.sent}
        run, outcome = msg.get("run"), msg["outcome"]
        if outcome["verdict"] != Verdict.OK.value or not outcome["program"]:
            self._result(run, "not_run", outcome["reason"], **timing)
            return
        from nmm_hri.execute.twin import TwinRefused, twin_world_from_scene
        from nmm_hri.motion.plans import PlanCache
        from nmm_hri.system import make_verifier

        scene = scene_from_dict(msg["scene"])
        program = program_from_json(outcome["program"], source=outcome.get("planner", "wire"))
        # the same recipe as the single process: reachability and clearance on a twin of the
        # scene, and the person checks on the latest tracked skeleton
        try:
            twin = twin_world_from_scene(scene)
        except TwinRefused as exc:  # nothing moves on a program that cannot be checked
            self._result(run, "refused", f"the execution node cannot check the program: {exc}",
                         **timing)
            return
        plans = PlanCache(joints=lambda: twin.data.qpos[:6])
        verifier = make_verifier(self.config, twin, lambda: self.person, plans)
        report, verified = verifier.verify(program, scene)
        if verified is None:
            self._result(run, "refused", f"the execution node's verifier refused the program: "
                         f"{report.reason}", **timing)
            return
        missing = [s for s in self.require if not self.peers.get(s)]
        if missing:
            self._result(run, "refused", f"not started: the {', '.join(missing)} node(s) that "
                         "can stop the robot are not running", **timing)
            return
        if self.robot_kind == "none":
            self._result(run, ExecutionStatus.SUCCEEDED.value, "robot 'none': not executed",
                         **timing)
            return
        with self.lock:
            if self.running_run is not None:
                self._result(run, "refused", "the robot is busy with another command", **timing)
                return
            self.running_run = run
            self.stop_reason = None
        self._worker = threading.Thread(target=self._execute, args=(run, verified, scene, timing),
                                        daemon=True)
        self._worker.start()

    def _real_arm(self) -> bool:
        from nmm_hri.system import robot_choice

        return not robot_choice(self.robot_kind)[0].simulated

    def _make_robot(self, scene: SceneState) -> None:
        from nmm_hri.execute.twin import twin_world_from_scene
        from nmm_hri.system import make_robot

        if self._real_arm():
            self.world = None
            self.robot = make_robot(self.robot_kind)
            self.robot.connect()
            return
        self.world = twin_world_from_scene(scene)
        if self.pace > 0:
            t0, w0, world = time.perf_counter(), self.world.time, self.world

            def pace(_: Any) -> None:
                ahead = (world.time - w0) / self.pace - (time.perf_counter() - t0)
                if ahead > 0.002:
                    time.sleep(ahead)

            self.world.add_step_hook(pace)
        self.robot = make_robot(self.robot_kind, self.world)
        self.robot.connect()

    def _execute(self, run: Any, verified: Any, scene: SceneState, timing: dict[str, Any]
                 ) -> None:
        from nmm_hri.execute.executor import Executor

        stop_states = threading.Event()
        try:
            self._make_robot(scene)
            with self.lock:
                self.executor = Executor(self.robot, self.world, on_step=lambda i, plan:
                                         self._state(run, i, plan.call.skill))
                stop_early = self.stop_reason
            if stop_early:
                self.executor.stop()
            threading.Thread(target=self._state_loop, args=(run, stop_states),
                             daemon=True).start()
            if self._real_arm():
                from nmm_hri.execute.twin import run_with_twin_check

                result = run_with_twin_check(
                    self.robot, verified, scene,
                    runner=lambda r, v, s: self.executor.run(v, s))
            else:
                result = self.executor.run(verified, scene)
            still = self._robot_still()
            message = result.message
            if result.status is ExecutionStatus.STOPPED and self.stop_reason:
                message = f"robot stopped: {self.stop_reason} ({result.message})"
            self._result(run, result.status.value, message, robot_still=still,
                         execution=result_to_dict(result), **timing)
            if result.status is ExecutionStatus.STOPPED:
                self.bus.report(message, run=run, robot_still=still)
        except Exception as exc:  # report every failure; the robot is halted below
            self._result(run, ExecutionStatus.FAILED.value, f"execution failed: {exc}", **timing)
        finally:
            stop_states.set()
            with self.lock:
                self.running_run = None
                self.executor = None
            if self.robot is not None:
                try:
                    self.robot.disconnect()
                except Exception as exc:
                    _log(self.stage, f"disconnect failed: {exc}")
            if self.world is not None:
                self.world.close()

    def _robot_still(self) -> bool:
        """Is the arm holding still? (sim: 0.3 s more physics with the last command held;
        the joints must not drift; a real arm: the controller's own report)."""
        if self.world is None:  # a real arm: halted by stopJ/stopL, or by its own fault
            return True
        import numpy as np

        q0 = np.array(self.world.data.qpos[:6])
        self.world.step(max(1, round(0.3 / self.world.timestep)))
        drift = float(np.max(np.abs(np.asarray(self.world.data.qpos[:6]) - q0)))
        speed = float(np.max(np.abs(np.asarray(self.world.data.qvel[:6]))))
        return drift < 0.01 and speed < 0.02

    def _state(self, run: Any, step: int, skill: str) -> None:
        self.bus.publish(self.keys.robot_state, {"type": "robot_state", "run": run,
                                                 "step": step, "skill": skill,
                                                 "joints": self._joints()})

    def _joints(self) -> list[float] | None:
        try:
            if self.world is not None:
                return [float(v) for v in self.world.data.qpos[:6]]
            return list(self.robot.state().joints_rad) if self.robot is not None else None
        except Exception:
            return None

    def _state_loop(self, run: Any, done: threading.Event) -> None:
        while not done.wait(1.0 / self.state_hz):
            self.bus.publish(self.keys.robot_state, {"type": "robot_state", "run": run,
                                                     "joints": self._joints()})


# --------------------------------------------------------------------------- ui


class UINode(Node):
    """Shows what the system heard, chose and did, and every lost node; sends stops.

    jsonl: print one JSON object per event on stdout (for tests and other programs)."""

    stage = "ui"

    def __init__(self, bus: Bus, *, jsonl: bool = False, out: Any = None) -> None:
        super().__init__(bus)
        self.jsonl = jsonl
        self.out = out or sys.stdout
        self.results: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []

    def _emit(self, event: dict[str, Any], text: str) -> None:
        if self.jsonl:
            print(json.dumps(event, default=str), file=self.out, flush=True)
        else:
            print(text, file=self.out, flush=True)

    def setup(self) -> None:
        k = self.keys
        self.bus.subscribe(k.outcome, self._on_outcome)
        self.bus.subscribe(k.result, self._on_result)
        self.bus.subscribe(k.events, self._on_event)
        self._state_seen: set[Any] = set()
        self.bus.subscribe(k.robot_state, self._on_state)

    def _on_outcome(self, msg: dict[str, Any], meta: Meta) -> None:
        o = msg["outcome"]
        program = "; ".join(s["skill"] + "(" + ", ".join(f"{a}={v}" for a, v in s.items()
                                                         if a != "skill") + ")"
                            for s in o["program"] or [])
        self._emit({"event": "outcome", "run": msg["run"], "verdict": o["verdict"],
                    "reason": o["reason"], "program": o["program"],
                    "heard": " ".join(o["transcript"])},
                   f"heard: {' '.join(o['transcript'])}\n{o['verdict']}: {o['reason']}"
                   + (f"\nprogram: {program}" if program else ""))

    def _on_result(self, msg: dict[str, Any], meta: Meta) -> None:
        self.results.append(msg)
        self._emit({"event": "result", **msg}, f"robot: {msg['status']}: {msg['message']}")

    def _on_state(self, msg: dict[str, Any], meta: Meta) -> None:
        if "step" in msg and (msg["run"], msg["step"]) not in self._state_seen:
            self._state_seen.add((msg["run"], msg["step"]))
            self._emit({"event": "step", "run": msg["run"], "step": msg["step"],
                        "skill": msg["skill"]}, f"robot: step {msg['step'] + 1}: {msg['skill']}")

    def _on_event(self, msg: dict[str, Any], meta: Meta) -> None:
        self.events.append(msg)
        self._emit({"event": "report", **msg}, f"[{msg.get('stage')}] {msg.get('text')}")

    def on_lost(self, stage: str) -> None:
        self._emit({"event": "node_lost", "stage": stage}, f"the {stage} node is gone")

    def _on_stage(self, stage: str, alive: bool) -> None:
        if alive and not self.peers.get(stage) and stage != self.stage:
            self._emit({"event": "node_up", "stage": stage}, f"the {stage} node is up")
        super()._on_stage(stage, alive)

    def request_stop(self) -> None:
        self.bus.publish(self.keys.stop, {"type": "stop"})

    def run_forever(self) -> None:
        if sys.stdin is not None and not sys.stdin.isatty():
            return super().run_forever()
        for line in sys.stdin:  # type "stop" + Enter to stop the robot
            if line.strip().lower() in ("s", "stop"):
                self.request_stop()
        super().run_forever()


NODES: dict[str, type[Node]] = {n.stage: n for n in (SensorsNode, SpeechNode, PerceptionNode,
                                                      FusionNode, ExecutionNode, UINode)}
