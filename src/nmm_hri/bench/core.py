"""Benchmarks of the core: clutter accuracy of deictic fusion, replay speed."""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

from nmm_hri.pipeline import interpret
from nmm_hri.progress import Bar
from nmm_hri.session import parse_session
from nmm_hri.session.synth import Person, default_scene, scripted_session, six_cups_scene


def clutter_trial(seed: int, *, distance_m: float = 2.0, noise_deg: float = 3.0,
                  offset_deg: float = 0.0, spacing_m: float = 0.25,
                  word_jitter_s: float = 0.15) -> tuple[str, str | None, str]:
    """One trial: a person distance_m away points at a random cup of six and says
    "pick this cup". Returns (target, chosen object or None, verdict)."""
    rng = np.random.default_rng(seed)
    scene = six_cups_scene(spacing_m)
    target = scene.objects[int(rng.integers(len(scene.objects)))].id
    lateral = float(rng.uniform(-0.4, 0.4))
    person = Person.at_distance(distance_m, lateral, noise_deg=noise_deg, offset_deg=offset_deg)
    data = scripted_session(scene, [("pick this cup", target), ("finish", None)],
                            person=person, rng=rng, word_jitter_s=word_jitter_s)
    session = parse_session(data)
    outcome = interpret(session.words, session.rays, session.scene)
    chosen = outcome.sequence.subcommands[0].object_id if outcome.sequence.subcommands else None
    return target, chosen, outcome.verdict.value


def bench_clutter(trials: int = 1000, seed: int = 0, **kw: Any) -> dict[str, Any]:
    correct = wrong = clarify = 0
    for i in Bar(range(trials), desc="bench fusion", unit="trial"):
        target, chosen, _ = clutter_trial(seed + i, **kw)
        if chosen == target:
            correct += 1
        elif chosen is None:
            clarify += 1
        else:
            wrong += 1
    return {"trials": trials, "accuracy": correct / trials, "wrong_object": wrong / trials,
            "asked_to_clarify": clarify / trials, **kw}


def long_session(subcommands: int = 20, seed: int = 0) -> dict[str, Any]:
    """A session of `subcommands` alternating picks and puts, for the replay-speed bench."""
    scene = default_scene()
    cups = ["cup_red", "cup_blue"]
    places = [("put it on that plate", "plate"), ("put it in that bowl", "bowl_green"),
              ("put it in that bowl", "bowl_yellow")]
    script: list[tuple[str, str | None]] = []
    for k in range(subcommands // 2):
        script.append(("pick this cup", cups[k % 2]))
        script.append(places[k % 3])
    script.append(("finish", None))
    return scripted_session(scene, script, rng=np.random.default_rng(seed), person=Person(
        noise_deg=2.0))


def bench_replay(subcommands: int = 20, repeats: int = 30) -> dict[str, Any]:
    """Time the full replay (parse + fusion + compile + verify) of a long session."""
    text = json.dumps(long_session(subcommands))
    times = []
    n_sub = 0
    for _ in Bar(range(repeats), desc="bench replay", unit="replay"):
        t0 = time.perf_counter()
        session = parse_session(json.loads(text))
        outcome = interpret(session.words, session.rays, session.scene)
        times.append(time.perf_counter() - t0)
        n_sub = len(outcome.sequence.subcommands)
    arr = np.array(times) * 1000.0
    return {"subcommands": n_sub, "rays": text.count('"direction"'), "repeats": repeats,
            "replay_ms_median": round(float(np.median(arr)), 2),
            "replay_ms_p95": round(float(np.percentile(arr, 95)), 2),
            "verdict": outcome.verdict.value}
