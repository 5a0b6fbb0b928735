"""The world thread: the ONE thread that touches MuJoCo.

It owns the SimWorld and the InteractionSystem. When idle it advances the world in scaled
real time; a frame hook renders the camera (also while a program runs: SimRobot steps the
physics inside Executor.run) and publishes each frame with its overlay. Requests from the
web server (text, tap, confirm, cancel, act, microphone words) arrive on a queue and are
handled between frames; STOP does not queue: stop_now() calls InteractionSystem.stop(),
which only sets flags, so the arm halts at its next physics step.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import ExecutionStatus, PointingRay, SceneState, Verdict, Word
from nmm_hri.pipeline import Outcome
from nmm_hri.ui.dialogue import (
    Question,
    answer_object,
    is_no,
    is_yes,
    question_for,
    resolve_with,
)
from nmm_hri.ui.frames import FrameStreamer
from nmm_hri.ui.hub import Hub
from nmm_hri.ui.overlay import Projector, object_at, overlay, pointed_object, ray_end
from nmm_hri.ui.view import PageView, step_status, technical
from nmm_hri.ui.words import (
    describe_step,
    object_name,
    plain,
    sentence,
    short_name,
    verdict_words,
)
from nmm_hri.vocabulary import default_vocabulary, split_tokens

log = logging.getLogger(__name__)

ROBOT_CHAIN = ("base", "shoulder", "upper_arm", "forearm", "wrist1", "wrist2", "wrist3",
               "flange")
HALT_SPEED_RAD_S = 0.02  # the arm counts as halted below this joint speed


def calls_off(text: str) -> bool:
    """The words call a command off: "no", a cancel ("never mind", "no need", "forget it"),
    or a marker with nothing after it ("wait!", "hang on")."""
    from nmm_hri.understanding import default_lexicon, understand

    if is_no(text) or tuple(split_tokens(text)) in default_lexicon().repair:
        return True
    words = [Word(tok, 0.3 * k, 0.3 * k + 0.25) for k, tok in enumerate(text.split())]
    reading = understand(words)
    return bool(reading.cancelled) or (
        bool(reading.tokens) and reading.tokens[0].kind == "repair"
        and not any(tok.kind == "action" for tok in reading.tokens))


@dataclass(frozen=True)
class UiConfig:
    """How `nmm-hri serve` runs the simulated system.

    time_scale: simulated seconds per wall second (1 = real time). fps: camera frames per
    wall second. image_width: width of the streamed camera image (same field of view as
    the 640x480 camera). confirm: a verified program waits for Confirm (or "yes")."""

    layout: str = "default"
    seed: int = 0
    fps: float = 15.0
    image_width: int = 480
    time_scale: float = 1.0
    confirm: bool = True
    jpeg_quality: int = 70
    journal: Path | None = None
    word_s: float = 0.32  # duration given to each typed word


@dataclass
class _Command:
    """The command being built: what was heard, tapped and seen, for re-fusion."""

    words: list[Word] = field(default_factory=list)
    taps: list[tuple[float, str]] = field(default_factory=list)
    rays: list[PointingRay] = field(default_factory=list)
    outcome: Outcome | None = None
    question: Question | None = None


class WorldThread(threading.Thread):
    def __init__(self, config: UiConfig, hub: Hub,
                 speech_status: Callable[[], dict[str, Any]] | None = None,
                 say: Callable[[str], None] | None = None) -> None:
        super().__init__(name="nmm-hri-world", daemon=True)
        self.config = config
        self.hub = hub
        self.speech_status = speech_status or (lambda: {"available": False,
                                                        "reason": "not configured"})
        self._say_fn = say
        self.requests: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()
        self.ready = threading.Event()
        self.error: str | None = None
        self._quit = threading.Event()
        self.state = "starting"
        self.message = ""
        self._cmd = _Command()
        self._open = False  # a command is open in the InteractionSystem
        self._pending_run: Outcome | None = None
        self._due_words: list[Word] = []
        self._act_end: float | None = None
        self._mic_t0: float | None = None
        self._boxes: list[dict[str, Any]] = []
        self._sim_t = 0.0  # latest physics time, written by the world thread only
        self._stop_request_t: float | None = None
        self._stop_tcp: npt.NDArray[np.float64] | None = None
        self._stop_speed = 0.0
        self._stop_excursion = 0.0
        self._halt_t: float | None = None
        self._halt_watch_until: float | None = None
        self.stop_latencies_s: list[float] = []
        self.frame_count = 0
        self._frames_failed = False
        self.vocab = default_vocabulary()
        self._stop_words = frozenset(self.vocab.control.get("stop", ("stop",)))
        self.info: dict[str, Any] = {}
        self._view = PageView()  # what the page shows now (see ui/view.py)
        # ask before every motion (always), only before a risky one (risky), or never
        self.confirm_mode = "always" if config.confirm else "never"

    # ------------------------------------------------------------------ any thread
    def submit(self, kind: str, **payload: Any) -> None:
        self.requests.put((kind, payload))

    def stop_if_called_off(self, text: str) -> bool:
        """From any thread, as words arrive (typed, or an utterance recognised): while the
        arm moves, words that call the command off stop it like STOP ("Bottle. Give me. ...
        Ah, no. No need." said as the arm starts). The world thread reads requests only
        between programs, so this cannot wait in its queue."""
        if self.state not in ("running", "acting") or not calls_off(text):
            return False
        self.stop_now("word")
        self.hub.publish_event({"type": "event", "kind": "notice",
                                "payload": {"text": f"I heard \u201c{text}\u201d and stopped."}})
        return True

    def stop_now(self, source: str = "button") -> None:
        """STOP from any thread: flags only, the world thread halts the arm at its next step."""
        running = self.ready.is_set() and self.error is None
        if running and self.system.busy:  # time the halt (simulated seconds)
            self._halt_t = None
            self._stop_tcp = None
            self._stop_request_t = self._sim_t
        if running:
            self.system.stop()
        self.requests.put(("stop", {"source": source}))

    def shutdown(self) -> None:
        self._quit.set()
        if self.ready.is_set() and self.error is None:
            self.system.stop()

    # ------------------------------------------------------------------ world thread
    def run(self) -> None:
        try:
            self._setup()
        except Exception as exc:  # report it on the page and in the log, do not hang
            log.exception("the world thread could not start")
            self.error = f"{type(exc).__name__}: {exc}"
            self.ready.set()
            return
        self.ready.set()
        try:
            while not self._quit.is_set():
                self._drain()
                if self._pending_run is not None:
                    outcome, self._pending_run = self._pending_run, None
                    self._execute(outcome)
                    continue
                self.world.advance(self._frame_period)
                self._after_tick()
        except Exception as exc:
            log.exception("the world thread failed")
            self.error = f"{type(exc).__name__}: {exc}"
            self._publish_state()
        finally:
            self.world.clear_frame_hooks()
            self.frames.close()
            self.world.close()
            if self.journal is not None:
                self.journal.close()

    def _setup(self) -> None:
        from dataclasses import replace

        import mujoco

        from nmm_hri.journal import Journal
        from nmm_hri.runtime import Stages
        from nmm_hri.sim.world import SimWorld
        from nmm_hri.system import active_config, build_system

        cfg = self.config
        self.world = SimWorld(cfg.layout, seed=cfg.seed)
        self.journal = Journal(cfg.journal) if cfg.journal is not None else None
        speech = self.speech_status()
        stages = Stages(speech=speech.get("name", "typed text") if speech.get("available")
                        else "typed text (speech not installed)")
        # the user's config (person limits, planner, data files) on this page's table
        self.system = build_system(replace(active_config(), layout=cfg.layout, seed=cfg.seed),
                                   world=self.world, journal=self.journal,
                                   events=self._on_event, stages=stages)
        m = self.world.model
        self._chain = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ROBOT_CHAIN]
        self._fingers = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
                         for n in ("finger_left", "finger_right")]
        intr = self.world.camera_intrinsics()
        width = cfg.image_width
        height = round(width * intr.height / intr.width)
        self.projector = Projector(intr, self.world.T_base_camera(), width, height)
        # the camera renders in its own thread, so the physics of a motion goes on meanwhile
        self.frames = FrameStreamer(m, width, height, self.hub.publish_frame,
                                    jpeg_quality=cfg.jpeg_quality)
        self.frames.start()
        self.frames.ready.wait(60)
        if self.frames.error is not None:
            raise RuntimeError(f"the camera renderer did not start: {self.frames.error}")
        self._frame_period = cfg.time_scale / cfg.fps  # simulated s between ray/pacing ticks
        self._wall0 = time.perf_counter()
        self._next_frame_wall = self._wall0
        self._sim0 = self.world.time
        self.world.add_frame_hook(self._on_frame, self._frame_period)
        self.world.add_step_hook(self._on_step)
        self.info = {
            "layout": cfg.layout, "fps": cfg.fps, "time_scale": cfg.time_scale,
            "confirm": cfg.confirm, "image": [width, height],
            "pointing_arm": self.system.fusion_config.arm,
            "stages": {"scene": stages.scene, "pointing": stages.pointing,
                       "speech": stages.speech, "planner": stages.planner},
            "objects": [{"id": o.id, "cls": o.cls, "colour": o.colour,
                         "name": short_name(o.id, self.world.scene_state())}
                        for o in self.world.scene_state().objects],
            "pronouns": list(self.vocab.control.get("pronouns", ())),
            "table": {"x": [-0.22, 0.88], "y": [-0.72, 0.72]},
            "camera": {"pos": list(self.world.spec.camera.pos),
                       "target": list(self.world.spec.camera.target)},
        }
        self._set_state("idle", READY)

    # ------------------------------------------------------------------ hooks
    def _on_step(self, world: Any) -> None:
        """After every physics step: keep the clock, send a due frame, time a STOP's halt."""
        t = world.time
        self._sim_t = t
        if time.perf_counter() >= self._next_frame_wall:
            self._send_frame(world)
        if self._stop_request_t is None:
            return
        qd = float(np.max(np.abs(world.data.qvel[:6])))
        tcp = world.tcp_pose()[:3, 3]
        if self._stop_tcp is None:
            self._stop_tcp = tcp.copy()
            self._stop_speed = qd
            self._stop_excursion = 0.0
        self._stop_excursion = max(self._stop_excursion,
                                   float(np.linalg.norm(tcp - self._stop_tcp)))
        if self._halt_t is None:
            if qd < HALT_SPEED_RAD_S and not getattr(self.system.robot, "_stop_requested",
                                                     False):
                self._halt_t = t
                self._halt_watch_until = t + 0.5
        elif self._halt_watch_until is not None and t >= self._halt_watch_until:
            offset = float(np.linalg.norm(tcp - self._stop_tcp))
            latency = self._halt_t - self._stop_request_t
            self.stop_latencies_s.append(latency)
            self._publish("stop_report", {
                "latency_ms": round(latency * 1000.0, 1),
                "tcp_max_excursion_mm": round(self._stop_excursion * 1000.0, 2),
                "tcp_offset_after_0_5s_mm": round(offset * 1000.0, 2),
                "joint_speed_at_stop_rad_s": round(self._stop_speed, 3),
                "t_request": round(self._stop_request_t, 3),
                "t_halted": round(self._halt_t, 3)})
            self._stop_request_t = None
            self._stop_tcp = None
            self._halt_watch_until = None

    def _on_frame(self, world: Any) -> None:
        """Every frame period of simulated time: rays to fusion, words heard, pacing."""
        t = world.time
        if self._open and self.state in ("listening", "acting"):
            ray = world.pointing_ray()
            self.system.see(ray)
            self._cmd.rays.append(ray)
        self._hear_due(t)
        self._pace(t)

    def _send_frame(self, world: Any) -> None:
        """A camera frame every 1/fps wall seconds (also when the simulation runs slower than
        time_scale on a loaded machine): the overlay now, the image from the render thread."""
        now = time.perf_counter()
        period = 1.0 / self.config.fps
        self._next_frame_wall = max(self._next_frame_wall + period, now + 0.5 * period)
        t = world.time
        ray = world.pointing_ray()
        objects = [world.scene_object(oid) for oid in world.objects]
        pointed, _ = pointed_object(ray, objects)
        joints = {k: list(v) for k, v in world.skeleton().joints.items()}
        ov = overlay(self.projector, objects, joints, ray, pointed)
        self._boxes = ov["objects"]
        cands = list(self._cmd.question.candidates) if self._cmd.question else []
        selected = [obj for _, obj in self._cmd.taps]
        xpos = world.data.xpos
        header = {
            "t": round(t, 3), "n": self.frame_count, "overlay": ov, "state": self.state,
            "candidates": cands, "selected": selected,
            "arm_speed": round(float(np.max(np.abs(world.data.qvel[:6]))), 3),  # rad/s
            "scene3d": {
                "objects": [{"id": o.id, "colour": o.colour, "cls": o.cls,
                             "p": [round(v, 4) for v in o.position],
                             "w": round(o.width_m, 3), "h": round(o.height_m, 3)}
                            for o in objects],
                "robot": [[round(float(v), 4) for v in xpos[b]] for b in self._chain],
                "fingers": [[round(float(v), 4) for v in xpos[b]] for b in self._fingers],
                "tcp": [round(float(v), 4) for v in world.tcp_pose()[:3, 3]],
                "human": {k: [round(float(x), 4) for x in v] for k, v in joints.items()},
                "ray": [list(ray.origin), [float(v) for v in ray_end(ray)]],
            },
        }
        self.frame_count += 1
        self.frames.offer(world.data, header)
        if self.frames.error is not None and not self._frames_failed:
            self._frames_failed = True  # say it once; the robot and STOP go on regardless
            self._notice(f"the camera view stopped: {self.frames.error}")

    def _pace(self, t: float) -> None:
        """Sleep so that simulated time runs at time_scale x wall time (never catch up)."""
        target = self._wall0 + (t - self._sim0) / self.config.time_scale
        now = time.perf_counter()
        if target > now:
            time.sleep(min(target - now, 0.5))
        elif now - target > 0.25:  # behind (slow rendering): re-anchor, do not burst
            self._wall0, self._sim0 = now, t

    # ------------------------------------------------------------------ events out
    def _on_event(self, kind: str, payload: dict[str, Any]) -> None:
        """Every InteractionSystem event (any thread) goes to the pages."""
        self.hub.publish_event({"type": "event", "kind": kind, "payload": payload,
                                "t": round(self._sim_t, 3)})
        if kind == "step" and threading.current_thread() is self:  # the program runs here
            self._step_started(int(payload.get("index", 0)))

    def _step_started(self, index: int) -> None:
        v = self._view
        for i, s in enumerate(v.steps):
            s["status"] = step_status(i, index)
        v.step = index + 1
        what = v.steps[index]["text"] if index < len(v.steps) else "moving"
        self._set_state("running", f"Step {index + 1} of {len(v.steps)}: {what}. "
                        "Press STOP to halt the arm.")

    def _notice(self, text: str) -> None:
        """A short answer to what the person just did ("there is no object there")."""
        self._publish("notice", {"text": text})
        self._view.notice = plain(text, self._scene_or_none())
        self._publish_state()

    def _publish(self, kind: str, payload: dict[str, Any]) -> None:
        self.hub.publish_event({"type": "event", "kind": kind, "payload": payload,
                                "t": round(self._sim_t, 3)})

    def _say(self, text: str) -> None:
        """What the robot says: on the page always, aloud when spoken feedback is on."""
        self._publish("robot_says", {"text": text})
        if self._say_fn is not None:
            self._say_fn(text)

    def _set_state(self, state: str, message: str = "", phase: str | None = None) -> None:
        """The system's state (idle, listening, acting, clarify, confirm, running) and the
        page's phase (ui/view.py; by default the one the state implies)."""
        self.state = state
        self.message = message
        self._view.enter(phase or _PHASE_OF[state], plain(message, self._scene_or_none()))
        self._publish_state()

    def _publish_state(self) -> None:
        q = self._cmd.question
        scene = self._scene_or_none()
        selected = [object_name(obj, scene) for _, obj in self._cmd.taps]
        self.hub.publish_event({
            "type": "state", "state": self.state, "message": self.message,
            "view": self._view.to_json(selected),
            "error": self.error,
            "question": None if q is None else {
                "text": q.text, "candidates": [
                    {"id": c, "name": object_name(c, self._scene_or_none())}
                    for c in q.candidates]},
            "selected": [obj for _, obj in self._cmd.taps],
            "speech": self.speech_status(),
            "info": self.info,
        })

    def _scene_or_none(self) -> SceneState | None:
        try:
            return self.system.scene()
        except Exception:  # only for naming things on the page
            return None

    # ------------------------------------------------------------------ requests
    def _drain(self) -> None:
        while True:
            try:
                kind, payload = self.requests.get_nowait()
            except queue.Empty:
                return
            handler = getattr(self, f"_req_{kind}", None)
            if handler is None:
                self._notice(f"unknown request {kind!r}")
                continue
            try:
                handler(**payload)
            except Exception as exc:  # one bad request must not kill the world thread
                log.exception("request %s failed", kind)
                self._notice(f"{kind} failed: {exc}")

    def _begin(self) -> None:
        if not self._open:
            self._view.new_command()
            self._cmd = _Command()
            self.system.begin()
            self._open = True

    def _reset(self) -> None:
        self._cmd = _Command()
        self._open = False
        self._due_words = []
        self._act_end = None
        self._mic_t0 = None
        self.world.human.clear()

    def _req_stop(self, source: str = "button") -> None:
        if not self.system.busy:
            # nothing was moving: the flag must not halt the next program
            self.system.robot.clear_stop()
        self._pending_run = None
        self._reset()
        if self._view.phase == "stopped":  # a program was halted: its view stays
            return
        self._view.new_command()
        self._set_state("idle", "Stopped. Nothing is moving.", phase="stopped")

    def _req_cancel(self) -> None:
        if self.state == "running":
            self._notice("the robot is moving: use STOP")
            return
        self._pending_run = None
        self._reset()
        self._view.new_command()
        self._set_state("idle", "Cancelled. Nothing will move.")

    def _req_confirm(self) -> None:
        if self.state != "confirm" or self._cmd.outcome is None:
            self._notice("there is nothing to confirm")
            return
        self._pending_run = self._cmd.outcome

    def _req_tap(self, object_id: str | None = None, u: float | None = None,
                 v: float | None = None) -> None:
        if object_id is None and u is not None and v is not None:
            object_id = object_at(self._boxes, u, v)
        if object_id is None:
            self._notice("there is no object there")
            return
        if object_id not in self.world.objects:
            self._notice(f"I see no {object_id}")
            return
        if self.state == "clarify" and self._cmd.question is not None:
            self._answer(object_id)
            return
        if self.state in ("running", "acting"):
            self._notice("wait until the robot has finished, or STOP")
            return
        if self.state == "confirm":
            self._notice("confirm or cancel the program first")
            return
        self._begin()
        t = self.world.time
        self.system.tap(object_id, t)
        self._cmd.taps.append((t, object_id))
        n = len(self._cmd.taps)
        name = object_name(object_id, self.system.scene())
        self._set_state("listening", f"You chose {name}. Now say or type what to do with it."
                        if n == 1 else f"You chose {name} as well. Now say or type what to "
                        "do.")

    def _req_confirm_mode(self, mode: str) -> None:
        """The carer's choice: ask before every motion, or only before a risky one."""
        if mode not in CONFIRM_MODES:
            self._notice(f"unknown confirm mode {mode!r}")
            return
        self.confirm_mode = mode
        self.info = {**self.info, "confirm_mode": mode}
        self._publish_state()

    def _req_pointing_arm(self, arm: str) -> None:
        """The carer's choice of the arm that points (a left-handed person, or either): it
        holds from the next command on."""
        if arm not in POINTING_ARMS:
            self._notice(f"unknown pointing arm {arm!r}: expected one of "
                         f"{', '.join(POINTING_ARMS)}")
            return
        self.system.fusion_config = dataclasses.replace(self.system.fusion_config, arm=arm)
        self.info = {**self.info, "pointing_arm": arm}
        self._publish_state()

    def _asks_first(self, program: list[dict[str, Any]]) -> bool:
        if self.confirm_mode == "always":
            return True
        if self.confirm_mode == "risky":
            return any(step.get("skill") in RISKY_SKILLS for step in program)
        return False

    def _req_text(self, text: str) -> None:
        self._words_in(text, None)

    def _req_mic_start(self) -> None:
        if self.state in ("running", "acting"):
            return
        self._mic_t0 = self.world.time
        if self.state not in ("clarify", "confirm"):
            self._begin()
            self._set_state("listening", "I am listening.")

    def _req_speech_start(self) -> None:
        """The always-on listener heard speech begin: the words' clock starts here, but the
        page changes only when the words come (a spoken "stop" must leave "Stopped" shown)."""
        if self.state not in ("running", "acting"):
            self._mic_t0 = self.world.time

    def _req_heard(self, words: list[tuple[str, float, float, float]], t0: float | None = None,
                   reason: str | None = None) -> None:
        base = self._mic_t0 if self._mic_t0 is not None else self.world.time
        heard = [Word(w, base + a, base + max(a, b), c) for w, a, b, c in words]
        self._mic_t0 = None
        if not heard:
            if self.state == "listening" and not self._cmd.taps:
                self._reset()
            said = "I did not hear any words." if not reason else \
                f"I did not hear any words ({reason})."
            if self.state == "listening" and self._cmd.taps:
                self._view.notice = said
                self._publish_state()
            else:
                self._set_state(self.state if self.state != "listening" else "idle", said,
                                phase=self._view.phase if self.state != "listening" else None)
            return
        self._words_in(" ".join(w.text for w in heard), heard)

    def _req_act(self, name: str) -> None:
        from nmm_hri.demo import ScriptedSpeaker
        from nmm_hri.session.examples import PAPER_SCENARIOS

        scenario = next((s for s in PAPER_SCENARIOS if s.name == name), None)
        if scenario is None:
            self._notice(f"no example {name!r}")
            return
        if self.state in ("running", "acting", "confirm"):
            self._notice("finish, cancel or STOP the current command")
            return
        self._reset()
        self._begin()
        scene = self.system.scene()
        speaker = ScriptedSpeaker(self.config.word_s)
        t = self.world.time + 0.3
        for text, target in scenario.script:
            words, duration = speaker.say(text, t, scene)
            obj = scene.get(target) if target else None
            if obj is not None:
                self.world.human.point_at(obj.position, max(0.0, t - 0.6), duration + 0.6,
                                          raise_s=0.5, lower_s=0.5)
            self._due_words.extend(words)
            t += duration + 0.35
        self._act_end = t + 0.8
        self._set_state("acting", "Watch the person in the camera view: they speak and "
                        "point.")

    # ------------------------------------------------------------------ the command
    def _hear_due(self, t: float) -> None:
        heard = False
        while self._due_words and self._due_words[0].t_end <= t:
            w = self._due_words.pop(0)
            self._cmd.words.append(w)
            self.system.hear(w)
            heard = True
        if heard:
            self._view.heard = " ".join(w.text for w in self._cmd.words)
            self._publish_state()

    def _after_tick(self) -> None:
        if self._act_end is not None and self.world.time >= self._act_end \
                and not self._due_words:
            self._act_end = None
            self.world.human.clear()
            self._close()

    def _words_in(self, text: str, heard: list[Word] | None) -> None:
        tokens = split_tokens(text)
        if not tokens:
            return
        if set(tokens) & self._stop_words:
            self.stop_now("word")
            return
        if self.state in ("running", "acting"):
            self._notice("the robot is busy: wait, or STOP")
            return
        if self.state == "confirm":
            if is_yes(text):
                self._req_confirm()
                return
            if is_no(text):
                self._req_cancel()
                return
        if self.state == "clarify" and self._cmd.question is not None:
            obj = answer_object(text, self._cmd.question.candidates, self.system.scene(),
                                self.vocab)
            if obj is not None:
                self._answer(obj, said=text)
                return
            if is_no(text):
                self._req_cancel()
                return
            if not any((k := self.vocab.classify(tok)) and k[0] == "action" for tok in tokens):
                self._notice("I still do not know which one: tap it, or say its colour")
                return
        elif is_no(text) and self.state == "listening":
            self._req_cancel()
            return
        if self.state in ("clarify", "confirm"):  # a new command replaces the question
            self._reset()
        self._begin()
        typed = heard is None
        if heard is None:
            t = self.world.time
            heard = []
            for tok in text.split():
                heard.append(Word(tok, t, t + self.config.word_s))
                t += self.config.word_s * 0.25
        self._publish("said", {"text": text, "typed": typed})
        for w in heard:
            self._cmd.words.append(w)
            self.system.hear(w)
        self._view.heard = " ".join(w.text for w in self._cmd.words)
        self._set_state(self.state, "Let me think about that.", phase="heard")
        self._close()

    def _close(self) -> None:
        outcome = self.system.close()
        self._open = False
        self._after_outcome(outcome)

    def _after_outcome(self, outcome: Outcome) -> None:
        self._cmd.outcome = outcome
        self._cmd.question = None
        j = outcome.to_json()
        scene = self.system.scene()
        pronoun_times = {s["pronoun_t"]: s["object"] for s in j["sequence"]
                         if s["pronoun_t"] is not None}
        pronouns = set(self.vocab.control.get("pronouns", ()))
        transcript = []
        for w in self._cmd.words:
            toks = split_tokens(w.text)
            is_p = bool(set(toks) & pronouns)
            transcript.append({"text": w.text, "t_start": round(w.t_start, 3),
                               "t_end": round(w.t_end, 3), "pronoun": is_p,
                               "object": pronoun_times.get(w.t_start) if is_p else None})
        view = {
            "verdict": outcome.verdict.value, "reason": outcome.reason,
            "verdict_words": verdict_words(outcome.verdict.value, outcome.reason),
            "transcript": transcript,
            "sequence": j["sequence"],
            "program": j["program"] or [],
            "program_words": [describe_step(s, scene) for s in (j["program"] or [])],
            "checks": j["checks"], "planner": j["planner"],
            "intention": j["intention"],
        }
        if outcome.verdict is Verdict.CLARIFY:
            self._cmd.question = question_for(outcome.sequence) or Question(
                outcome.reason, (), -1)
        view["question"] = None if self._cmd.question is None else {
            "text": self._cmd.question.text,
            "candidates": list(self._cmd.question.candidates)}
        view["read_back"] = outcome.read_back
        self._publish("outcome_view", view)
        self._fill_view(outcome, view, j, transcript, scene)
        # a program that rests on a word the recogniser was unsure of is read back and
        # waits for a yes, even where programs otherwise run without asking
        ask = self._asks_first(j["program"] or []) or outcome.read_back is not None
        said = _spoken_outcome(outcome.verdict, view, ask, scene)
        if outcome.verdict is Verdict.OK and outcome.read_back is not None:
            said = f"{outcome.read_back} {said}"
        self._say(said)
        if outcome.verdict is Verdict.OK:
            if ask:
                self._set_state("confirm", (f"{outcome.read_back} " if outcome.read_back
                                            else "") + "Shall I go ahead? Press Go ahead (or "
                                                       "say 'yes'), or Cancel.")
            else:
                self._pending_run = outcome
        elif outcome.verdict is Verdict.CLARIFY:
            if self._cmd.question is not None and self._cmd.question.subcommand < 0:
                self._cmd.question = None
                self._view.question = None
                self._reset()
                self._set_state("idle", outcome.reason, phase="refused")
                return
            self._set_state("clarify", "I need to ask you something." if self._view.question
                            else outcome.reason)
        else:
            self._reset()
            self._set_state("idle", verdict_words(outcome.verdict.value, outcome.reason),
                            phase="refused")

    def _fill_view(self, outcome: Outcome, view: dict[str, Any], j: dict[str, Any],
                   transcript: list[dict[str, Any]], scene: SceneState | None) -> None:
        """The page's view of a fused and checked command, in plain words."""
        v = self._view
        ok = outcome.verdict is Verdict.OK
        v.understood = sentence(list(view["program_words"])) if ok else ""
        v.verdict = plain(view["verdict_words"], scene) if ok else ""
        v.steps = [{"text": w, "status": "pending"} for w in view["program_words"]] if ok \
            else []
        v.step = 0
        q = self._cmd.question
        v.question = None
        if outcome.verdict is Verdict.CLARIFY and q is not None:
            choices = [{"id": c, "name": short_name(c, scene),
                        "colour": getattr(scene.get(c) if scene else None, "colour", "")}
                       for c in q.candidates]
            text = re.sub(r"[:,]? *(please )?tap it on the camera view( or press its button)?",
                          "", plain(q.text, scene)).strip()
            text = text if text.endswith(("?", ".")) else text + "."
            if choices and not text.lower().startswith("which"):
                text = f"{text} Which one do you mean?"
            v.question = {"text": text, "choices": choices,
                          "how": "Press its button, tap it on the camera view, or say its "
                                 "colour." if choices else
                                 "Tap it on the camera view, or say its name."}
        v.tech = technical(j, transcript, list(view["program_words"]))

    def _answer(self, object_id: str, said: str | None = None) -> None:
        """The question's slot gets object_id (tapped, or named in the words `said`)."""
        cmd = self._cmd
        q = cmd.question
        assert q is not None and cmd.outcome is not None
        if q.candidates and object_id not in q.candidates:
            names = ", ".join(object_name(c, self.system.scene()) for c in q.candidates)
            self._notice(f"please choose one of: {names}")
            return
        words, taps = resolve_with(cmd.words, cmd.taps, cmd.outcome.sequence, q.subcommand,
                                   object_id, self.vocab)
        rays = cmd.rays
        self._publish("answer", {"object": object_id, "said": said})
        self._cmd = _Command(words=words, rays=rays)
        self.system.begin()
        self._open = True
        t = self.world.time
        for i, (_, obj) in enumerate(taps):
            self.system.tap(obj, t + i * 1e-3)
            self._cmd.taps.append((t + i * 1e-3, obj))
        for r in rays:
            self.system.see(r)
        for w in words:
            self.system.hear(w)
        self._close()

    # ------------------------------------------------------------------ motion
    def _execute(self, outcome: Outcome) -> None:
        self._set_state("running", "The arm is about to move. Press STOP to halt it.")
        result = self.system.execute(outcome)
        status = result.status
        v = self._view
        for s in result.steps:
            if s.index < len(v.steps):
                v.steps[s.index]["status"] = "done" if s.ok else "failed"
        if status is not ExecutionStatus.SUCCEEDED:
            for page_step in v.steps:
                if page_step["status"] in ("pending", "running"):
                    page_step["status"] = "not done"
        v.step = 0
        v.tech = {**v.tech, "result": f"{status.value}: {result.message}", "timings": [
            f"step {s.index + 1} {s.skill}: {s.duration_s:.2f} s simulated ({s.message})"
            for s in result.steps]}
        self._publish("result_view", {
            "status": status.value, "message": result.message,
            "steps": [{"index": s.index, "skill": s.skill, "ok": s.ok, "message": s.message}
                      for s in result.steps]})
        self._reset()
        self._say({ExecutionStatus.SUCCEEDED: "Done.",
                   ExecutionStatus.STOPPED: "I stopped. The arm is holding still."}.get(
                       status, f"It did not work: {result.message}"))
        if status is ExecutionStatus.SUCCEEDED:
            self._set_state("idle", "Done. Every step went as planned.", phase="done")
        elif status is ExecutionStatus.STOPPED:
            why = result.message if result.message.startswith("stopped: your") else ""
            self._set_state("idle", "Stopped. The arm is holding still."
                            + (f" ({why.split(';')[0]})" if why else ""), phase="stopped")
        else:
            self._set_state("idle", f"It did not work: {result.message}", phase="failed")


CONFIRM_MODES = ("always", "risky", "never")
POINTING_ARMS = ("right", "left", "either")
# what "only before risky motions" asks about: liquid poured, things thrown, the arm
# reaching to the person (a read-back of an unsure word is asked in every mode)
RISKY_SKILLS = frozenset({"pour", "throw", "hand_over"})
READY = "Ready. Tap an object, or say or type what to do."
_PHASE_OF = {"starting": "idle", "idle": "idle", "listening": "listening",
             "acting": "listening", "clarify": "question", "confirm": "confirm",
             "running": "moving"}


def _spoken_outcome(verdict: Verdict, view: dict[str, Any], confirm: bool,
                    scene: SceneState | None) -> str:
    """The sentence the robot says about a fused and checked command."""
    if verdict is Verdict.OK:
        steps = list(view["program_words"]) or ["do nothing"]
        text = f"I will {_and(steps)}."
        return text + (" Shall I go ahead?" if confirm else "")
    q = view.get("question")
    if verdict is Verdict.CLARIFY and q and q["candidates"]:
        # said, not read: "which cup, the red cup or the blue cup?" (no ids)
        objs = [scene.get(c) if scene is not None else None for c in q["candidates"]]
        classes = {o.cls for o in objs if o is not None}
        what = classes.pop() if len(classes) == 1 else "one"
        names = [object_name(c, scene) for c in q["candidates"]]
        return f"Which {what}, {_and(names, 'or')}?"
    if verdict is Verdict.CLARIFY:
        return str(view["reason"])
    return str(view["verdict_words"])


def _and(items: list[str], word: str = "and") -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + f" {word} " + items[-1]

