"""Trials of the paper's evaluation.

Interpretation trials (fast, many): a seeded random layout, a task, a participant and a
method; the user's words (scripted times, or the real ASR on a synthesised voice) and rays
go through fusion, the planner and the verifier; correct means the program's skills and
the chosen objects are the expected ones. Physical trials (slow, fewer): ours in the
MuJoCo scene, executed and judged from physics, with the latency of every stage.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nmm_hri.bench.paper.methods import (
    GESTURE_ERROR,
    TYPING_THINK_S,
    gesture_code,
    typing_time_s,
    verbal_script,
)
from nmm_hri.bench.paper.participants import CORRECTION_S, Participant, offset_xy_rad
from nmm_hri.fusion import CommandFuser, FusionConfig
from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.fusion.fuser import POLL_TICK_S, close_after_speech
from nmm_hri.messages import PointingRay, SceneObject, SceneState, Word
from nmm_hri.pipeline import plan_and_verify
from nmm_hri.session.examples import Scenario
from nmm_hri.session.synth import Person, pointing_rays

GROUPS = {"simple": "simple", "causal": "causal", "sequential": "sequential"}
FILLERS = ("um", "uh", "er")

# words -> (words heard on the session clock); the real ASR or the scripted text
Listener = Callable[[str, float, SceneState], list[Word]]


CONDITIONS = ("distinct", "alike")  # objects of a class differ in colour / all look the same
ALIKE_EXTRA = (("cup_3", "cup", "white", 0), ("cup_4", "cup", "white", 0))


def layout_scene(seed: int, holding: str | None = None, alike: bool = False) -> SceneState:
    """A seeded random layout of the standard objects, without building the physics.

    alike: two more cups, and every class with several objects (the four cups, the two
    bowls) in one colour, white, as in a kitchen cupboard: words must then say where an
    object is ("the second cup from the left"), pointing need not."""
    from nmm_hri.sim.layouts import STANDARD_OBJECTS, random_layout

    spec = random_layout(seed, objects=STANDARD_OBJECTS + ALIKE_EXTRA if alike
                         else STANDARD_OBJECTS)
    counts: dict[str, int] = {}
    for o in spec.objects:
        counts[o.cls] = counts.get(o.cls, 0) + 1
    objects = tuple(
        SceneObject(o.id, o.cls, "white" if alike and counts[o.cls] > 1 else o.colour,
                    (o.x, o.y, o.kind.height / 2.0), o.kind.height, o.kind.width,
                    o.kind.is_container)
        for o in spec.objects
    )
    return SceneState(objects, holding)


def scripted_listener(word_s: float) -> Listener:
    def listen(text: str, t_start: float, scene: SceneState) -> list[Word]:
        out = []
        t = t_start
        for tok in text.split():
            out.append(Word(tok, t, t + word_s))
            t += word_s + 0.08
        return out

    return listen


@dataclass
class TrialResult:
    method: str
    task: str
    group: str
    seed: int
    correct: bool
    interaction_s: float
    effort: int  # words spoken, characters typed or gestures made
    verdict: str
    reason: str
    corrections: int = 0
    latency_ms: dict[str, float] = field(default_factory=dict)
    condition: str = "distinct"


def _expected(outcome_json: dict[str, Any], task: Scenario) -> bool:
    if outcome_json["verdict"] != task.expect_verdict:
        return False
    skills = [s["skill"] for s in outcome_json["program"] or []]
    objects = [s["object"] for s in outcome_json["sequence"]]
    return skills == list(task.expect_skills) and objects == list(task.expect_objects)


def _speak(fragments: Sequence[tuple[str, str | None]], p: Participant, listen: Listener,
           scene: SceneState, rng: np.random.Generator
           ) -> tuple[list[Word], list[tuple[float, float, str]], float]:
    """Say the fragments with the participant's rate, pauses and fillers.

    Returns the heard words, the spoken span of each pointed fragment, and the end time."""
    words: list[Word] = []
    spans: list[tuple[float, float, str]] = []
    t = 0.3
    for text, target in fragments:
        if rng.random() < p.filler_prob:
            text = f"{FILLERS[int(rng.integers(len(FILLERS)))]} {text}"
        heard = listen(text, t, scene)
        n = len(text.split())
        t_end = t + n * (p.word_s + 0.08)
        if heard:
            t_end = max(t_end, heard[-1].t_end)
        words.extend(heard)
        if target is not None:
            spans.append((t, t_end, target))
        t = t_end + p.pause_s
    return words, spans, t


def _rays(spans: Sequence[tuple[float, float, str]], p: Participant, scene: SceneState,
          rng: np.random.Generator) -> tuple[list[PointingRay], int, float]:
    """The participant's pointing for each spoken span; with feedback, corrections.

    Returns the rays, the number of corrections and the time they added."""
    person = Person.at_distance(p.distance_m, p.lateral_m, noise_deg=p.noise_deg)
    offset = offset_xy_rad(p, rng)
    rays: list[dict[str, Any]] = []
    corrections = 0
    added = 0.0
    shift = 0.0
    objects = scene.objects
    for start, end, target in spans:
        obj = scene.get(target)
        assert obj is not None
        lo = start + shift - p.onset_lead_s
        hi = max(end + shift, lo + p.dwell_s)
        seg = pointing_rays(person, obj.position, lo, hi, rng, offset=offset)
        if p.feedback:
            probe = [PointingRay(r["t"], r["origin"], r["direction"]) for r in seg]
            # the page highlights the object nearest the ray, of any class
            seen = resolve_deictic(probe, objects, max_distance_m=0.2)
            if seen.object_id != target:  # the wrong object lights up: re-aim
                corrections += 1
                added += CORRECTION_S
                shift += CORRECTION_S
                seg = pointing_rays(person, obj.position, lo, hi + CORRECTION_S, rng)
        rays.extend(seg)
    rays.sort(key=lambda r: r["t"])
    return ([PointingRay(r["t"], r["origin"], r["direction"]) for r in rays], corrections,
            added)


def run_interpretation_trial(task: Scenario, method: str, seed: int, p: Participant,
                             listen: Listener | None = None,
                             condition: str = "distinct") -> TrialResult:
    # crc32, not hash(): str hashes change from one process to the next
    rng = np.random.default_rng(seed * 7919 + zlib.crc32(method.encode()) % 1000)
    scene = layout_scene(seed, task.holding, alike=condition == "alike")
    listen = listen or scripted_listener(p.word_s)
    config = FusionConfig()
    if method == "gesture_code":
        code = gesture_code(task.script)
        ok = bool(rng.random() > 1.0 - (1.0 - GESTURE_ERROR) ** code.symbols)
        return TrialResult(method, task.name, task.kind, seed, ok, code.duration_s,
                           code.symbols, "ok" if ok else "misrecognised", "",
                           condition=condition)
    fragments: list[tuple[str, str | None]]
    fragments = list(task.script) if method == "ours" else list(verbal_script(task.script,
                                                                             scene))
    if method == "typed_text":
        typed = [text for text, _ in fragments]
        chars, typing_s = typing_time_s(typed)
        words, t = [], 0.3
        for text in typed:
            for tok in text.split():
                words.append(Word(tok, t, t + 0.2))
                t += 0.2
        rays: list[PointingRay] = []
        speech_end = TYPING_THINK_S + typing_s
        effort, corrections, added = chars, 0, 0.0
    else:
        words, spans, speech_end = _speak(fragments, p, listen, scene, rng)
        speech_end -= p.pause_s  # _speak's end includes the pause after the last fragment
        rays, corrections, added = (_rays(spans, p, scene, rng) if method == "ours"
                                    else ([], 0, 0.0))
        speech_end += added
        effort = sum(len(text.split()) for text, _ in fragments)
    t0 = time.perf_counter()
    fuser = CommandFuser(scene.objects, config=config)
    for ray in rays:
        fuser.add_ray(ray)
    for word in sorted(words, key=lambda w: w.t_start):
        fuser.poll(word.t_start)  # a pause may close the command before this word
        fuser.add_word(word)
    # the end of the utterance as the runtime finds it: the fuser polled on a tick after
    # the last word (typed text is sent with Enter and closed at once, as the UI does)
    t_close = None if method == "typed_text" else close_after_speech(fuser, POLL_TICK_S)
    sequence = fuser.finish()
    outcome = plan_and_verify(sequence, scene)
    processing_s = time.perf_counter() - t0
    last_word = max((w.t_end for w in words), default=0.3)
    if method == "typed_text" or sequence.closed_by not in ("pause", "end"):
        closing = 0.0
    elif t_close is not None:
        closing = t_close - last_word
    else:  # no pause closes it (it asks a question): the long pause, as before
        closing = config.pause_s
    first_word = min((w.t_start for w in words), default=0.3)
    interaction = speech_end - first_word + closing + processing_s
    js = outcome.to_json()
    return TrialResult(method, task.name, task.kind, seed, _expected(js, task), interaction,
                       effort, js["verdict"], js["reason"], corrections,
                       {"fusion_plan_verify": processing_s * 1000.0}, condition)


def clutter_accuracy(spacing_m: float, trials: int, seed: int = 0, distance_m: float = 2.0,
                     noise_deg: float = 3.0) -> float:
    from nmm_hri.bench.core import bench_clutter

    return float(bench_clutter(trials, seed=seed, spacing_m=spacing_m, distance_m=distance_m,
                               noise_deg=noise_deg)["accuracy"])


def summarise(results: Sequence[TrialResult]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for method in sorted({r.method for r in results}):
        rs = [r for r in results if r.method == method]
        per_group = {}
        for group in ("simple", "causal", "sequential"):
            g = [r for r in rs if r.group == group]
            if g:
                per_group[group] = {
                    "accuracy": sum(r.correct for r in g) / len(g),
                    "trials": len(g),
                    "interaction_s_median": float(np.median([r.interaction_s for r in g])),
                    "effort_median": float(np.median([r.effort for r in g])),
                }
        out[method] = {
            "accuracy": sum(r.correct for r in rs) / len(rs),
            "trials": len(rs),
            "interaction_s_median": float(np.median([r.interaction_s for r in rs])),
            "interaction_s_mean": float(np.mean([r.interaction_s for r in rs])),
            "effort_median": float(np.median([r.effort for r in rs])),
            "corrections_per_trial": float(np.mean([r.corrections for r in rs])),
            "groups": per_group,
        }
    if "ours" in out:
        for method in out:
            if method != "ours":
                out[method]["interaction_time_ratio_ours_to_this"] = (
                    out["ours"]["interaction_s_mean"] / out[method]["interaction_s_mean"])
    return out


def angle_deg(a: Sequence[float], b: Sequence[float]) -> float:
    va, vb = np.asarray(a, float), np.asarray(b, float)
    c = float(va @ vb / (np.linalg.norm(va) * np.linalg.norm(vb)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))
