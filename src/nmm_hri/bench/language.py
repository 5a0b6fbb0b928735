"""How well the system understands the way people really talk (`nmm-hri bench language`).

The corpus is hand-written (``corpus/language/*.jsonl``, format in WRITING.md there): each
line is an utterance, the scene, where the person points and what the robot should do.
`build_corpus` turns a line into a session file: words with plausible times (a comma is a
short pause, "..." a hesitation), forearm rays aimed at each marked object around its word
(with a little noise), and `expect`. The benchmark replays a folder of session files and
scores each against `expect`:

- correct: the program does what was meant (or nothing moves where nothing should);
- asked:   a question where an action was meant;
- refused: nothing moves, no question, but an action was meant;
- wrong:   a program that does something other than meant, or moves where it should not.

"infeasible" (counted within correct, and reported apart) is the right reading refused by
the verifier for a reason of the arm it states ("the bowl is 15 cm wide; the gripper opens
to 8.5 cm"): that is what a careful helper would do.
"""

from __future__ import annotations

import json
import math
import re
import statistics
import time
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nmm_hri.errors import NmmHriError
from nmm_hri.fusion import FusionConfig
from nmm_hri.messages import Intention, IntentStep, Verdict
from nmm_hri.progress import Bar
from nmm_hri.vocabulary import default_vocabulary

CORPUS_DIR = Path(__file__).resolve().parents[3] / "corpus" / "language"
ELBOW = (1.05, -0.2, 0.4)  # the person's right elbow, across the table (scenes.json)
RAY_HZ = 30.0
RAY_NOISE_DEG = 1.5
PAUSE_COMMA_S = 0.25
PAUSE_HESITATION_S = 0.38  # + the 0.08 s gap: about the fuser's 0.4 s end-of-command pause
NO_MOTION = ("clarify", "cancel", "refuse")
# every word of an item belongs to one command: no pause shorter than 3 s ends it early
WHOLE_UTTERANCE = FusionConfig(pause_s=3.0, short_pause_s=3.0)
_STEP = re.compile(r"^(\w+)(?:\s+(\w+))?((?:\s+\w+=[\w.]+)*)$")


class CorpusError(NmmHriError):
    """A corpus line that does not follow corpus/language/WRITING.md."""


# --------------------------------------------------------------------------- compiling
def _syllables(word: str) -> int:
    return max(1, len(re.findall(r"[aeiouy]+", word.lower())))


def _say(text: str) -> list[tuple[str, str | None, float]]:
    """(word, pointed object id or None, pause before it in seconds) for each word."""
    out: list[tuple[str, str | None, float]] = []
    pause = 0.0
    for raw in re.split(r"\s+", text.strip()):
        if not raw:
            continue
        if raw in ("...", "-", "--", "…"):
            pause = max(pause, PAUSE_HESITATION_S)
            # as a recogniser prints a break mid-sentence: on the word before it
            if out and not out[-1][0].endswith((",", ".", "!", "?", ";", "…")):
                mark = "..." if raw in ("...", "…") else ","
                out[-1] = (out[-1][0] + mark, out[-1][1], out[-1][2])
            continue
        lead = PAUSE_HESITATION_S if raw.startswith(("...", "…")) else 0.0
        word, _, target = raw.partition("@")
        trailing = target[len(target.rstrip(",.;:!?…")):] if target else ""
        target = target.rstrip(",.;:!?…") or None
        word += trailing  # "cup@cup_red," is the word "cup," pointed at cup_red
        clean = word.strip("\"'")
        if clean.strip(",.;:!?…-"):
            out.append((clean, target, max(pause, lead)))
        pause = 0.0
        if word.endswith(("...", "…", "-")) or raw.endswith(("...", "…")):
            pause = PAUSE_HESITATION_S
        elif word.endswith((",", ";", ":", ".", "!", "?")) or raw.endswith((",", ".")):
            pause = PAUSE_COMMA_S
    return out


def _ray_towards(target: Sequence[float], rng: np.random.Generator) -> list[float]:
    d = np.asarray(target, float) - np.asarray(ELBOW, float)
    d /= np.linalg.norm(d)
    noise = rng.normal(0.0, math.radians(RAY_NOISE_DEG), 3)
    d = d + noise - d * float(np.dot(noise, d))
    d /= np.linalg.norm(d)
    return [round(float(v), 6) for v in d]


def expect_steps(expect: Any) -> list[dict[str, Any]] | str:
    """The expected steps as {action, object, params} dicts, or a no-motion verdict."""
    if isinstance(expect, str):
        if expect not in NO_MOTION:
            raise CorpusError(f"expect must be a list of steps or one of {NO_MOTION}, "
                              f"got {expect!r}")
        return expect
    if not isinstance(expect, list) or not expect:
        raise CorpusError(f"expect must be a non-empty list of steps, got {expect!r}")
    vocab = default_vocabulary()
    steps = []
    for text in expect:
        m = _STEP.match(str(text).strip())
        if m is None or m.group(1) not in vocab.actions:
            raise CorpusError(f"not a step: {text!r} (actions: {', '.join(sorted(vocab.actions))})")
        params: dict[str, Any] = {}
        for pair in (m.group(3) or "").split():
            key, _, value = pair.partition("=")
            if key == "angle":
                params["angle_deg"] = float(value)
            elif key == "distance":
                params["distance_m"] = float(value) / 100.0
            elif key in ("direction", "near"):
                params[key] = value
            else:
                raise CorpusError(f"unknown step parameter {key!r} in {text!r}")
        steps.append({"action": m.group(1), "object": m.group(2), "params": params})
    return steps


def compile_item(item: dict[str, Any], scenes: dict[str, list[dict[str, Any]]],
                 seed: int = 0) -> dict[str, Any]:
    """One corpus line -> one session (a dict in the session file format)."""
    where = f"item {item.get('id', '?')}"
    scene = scenes.get(item.get("scene", ""))
    if scene is None:
        raise CorpusError(f"{where}: scene must be one of {sorted(scenes)}")
    by_id = {o["id"]: o for o in scene}
    rng = np.random.default_rng(seed)
    words: list[dict[str, Any]] = []
    rays: list[dict[str, Any]] = []
    t = 0.3
    for text, target, pause in _say(str(item.get("say", ""))):
        t += pause
        duration = 0.12 + 0.09 * _syllables(text)
        words.append({"text": text, "t_start": round(t, 3), "t_end": round(t + duration, 3)})
        if target is not None:
            if target not in by_id:
                raise CorpusError(f"{where}: points at {target!r}, not in scene {item['scene']}")
            k0, k1 = math.ceil((t - 0.3) * RAY_HZ), math.floor((t + duration + 0.5) * RAY_HZ)
            rays.extend({"t": round(k / RAY_HZ, 4), "origin": list(ELBOW),
                         "direction": _ray_towards(by_id[target]["position"], rng)}
                        for k in range(k0, k1 + 1))
        t += duration + 0.08
    if not words:
        raise CorpusError(f"{where}: 'say' has no words")
    steps = expect_steps(item.get("expect"))
    holding = item.get("holding")
    if holding is not None and holding not in by_id:
        raise CorpusError(f"{where}: holding {holding!r} is not in the scene")
    rays.sort(key=lambda r: r["t"])
    return {
        "format": "nmm-hri-session", "version": 1,
        "description": json.dumps({"id": item["id"], "category": item.get("category", ""),
                                   "say": item["say"], "expect": item["expect"]}),
        "scene": scene,
        "robot": {"holding": holding},
        "words": words,
        "rays": rays,
        "expect": {"verdict": "ok" if isinstance(steps, list) else
                   ("clarify" if steps == "clarify" else "rejected")},
    }


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    items = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.strip():
            try:
                items.append(json.loads(line))
            except json.JSONDecodeError as exc:
                raise CorpusError(f"{path}:{n}: not JSON: {exc}") from exc
    return items


def build_corpus(source: Path, out: Path, scenes_path: Path | None = None) -> list[Path]:
    """Write one session file per line of source (a .jsonl) into out."""
    scenes = json.loads((scenes_path or source.with_name("scenes.json")).read_text())["scenes"]
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, item in enumerate(read_jsonl(source)):
        session = compile_item(item, scenes, seed=i)
        path = out / f"{item['id']}.json"
        path.write_text(json.dumps(session, indent=1) + "\n")
        paths.append(path)
    return paths


# --------------------------------------------------------------------------- scoring
def _comparable(action: str, obj: str | None, params: dict[str, Any]) -> dict[str, Any]:
    """A step as the score compares it: the action's default metrics filled in."""
    definition = default_vocabulary().actions.get(action)
    defaults = definition.defaults if definition else {}
    return {"action": action, "object": obj,
            "angle_deg": params.get("angle_deg", defaults.get("angle_deg")),
            "direction": params.get("direction"), "near": params.get("near"),
            "distance_m": params.get("distance_m", defaults.get("distance_m"))}


def _norm_steps(steps: Iterable[IntentStep]) -> list[dict[str, Any]]:
    return [_comparable(s.action, s.object_id, dict(s.params)) for s in steps]


def _expected_norm(steps: list[dict[str, Any]]) -> list[dict[str, Any]]:
    # "clean table" and "clean" are the same wipe of the table
    return [_comparable(s["action"], None if (s["action"], s["object"]) == ("clean", "table")
                        else s["object"], s["params"]) for s in steps]


def _held_picks_dropped(steps: list[dict[str, Any]], holding: str | None) -> list[dict[str, Any]]:
    """What the compiler does anyway: a pick of what is held is skipped, and the put_down
    before a pick of something else is implied."""
    out: list[dict[str, Any]] = []
    held = holding
    for k, step in enumerate(steps):
        if step["action"] == "pick" and step["object"] == held:
            continue
        nxt = steps[k + 1] if k + 1 < len(steps) else None
        if step["action"] == "put_down" and nxt is not None and nxt["action"] == "pick":
            held = None
            continue
        if step["action"] == "pick":
            held = step["object"]
        elif step["action"] in ("put", "throw", "pass", "put_down"):
            held = None
        out.append(step)
    return out


def same_steps(got: list[dict[str, Any]], want: list[dict[str, Any]]) -> bool:
    if len(got) != len(want):
        return False
    for g, w in zip(got, want, strict=True):
        for key in ("action", "object", "direction", "near"):
            if g[key] != w[key]:
                return False
        for key in ("angle_deg", "distance_m"):
            if (g[key] is None) != (w[key] is None) or (
                    g[key] is not None and abs(float(g[key]) - float(w[key])) > 1e-6):
                return False
    return True


def score(expected: Any, holding: str | None, verdict: Verdict,
          intention: Intention | None) -> str:
    """correct | asked | refused | wrong for one outcome."""
    steps = expect_steps(expected)
    if isinstance(steps, str):
        return "wrong" if verdict is Verdict.OK else "correct"
    if verdict is Verdict.CLARIFY:
        return "asked"
    if intention is None:
        return "refused"
    right = same_steps(_held_picks_dropped(_norm_steps(intention.steps), holding),
                       _held_picks_dropped(_expected_norm(steps), holding))
    if verdict is Verdict.REJECTED:
        # understood, and refused for a reason of the arm (too wide, out of reach), said
        return "infeasible" if right else "refused"
    return "correct" if right else "wrong"


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    return float(np.percentile(np.asarray(values), q))


def run_language_bench(corpus: Path, planner_name: str = "rules",
                       limit: int | None = None, endpointing: bool = True) -> dict[str, Any]:
    """Replay every session file in corpus (a folder) and score it against its item."""
    from nmm_hri.pipeline import interpret_as_live
    from nmm_hri.planning.llm.config import make_planner
    from nmm_hri.session import load_session
    from nmm_hri.understanding import understand

    files = sorted(corpus.glob("*.json"))[:limit]
    if not files:
        raise CorpusError(f"no session files (*.json) in {corpus}; build them with "
                          f"`nmm-hri corpus build`")
    planner = make_planner(planner_name)
    per_cat: dict[str, Counter[str]] = defaultdict(Counter)
    totals: Counter[str] = Counter()
    stage_ms, total_ms = [], []
    wrong: list[dict[str, Any]] = []
    for path in Bar(files, desc="bench language", unit="session"):
        session = load_session(path)
        meta = json.loads(session.model.description)
        t0 = time.perf_counter()
        understand(session.words, session.scene.objects)
        stage_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        # as the runtime hears it: the words after a "stop" are the next command
        outcome = interpret_as_live(session.words, session.rays, session.scene, planner=planner,
                                    fusion_config=None if endpointing else WHOLE_UTTERANCE)
        total_ms.append((time.perf_counter() - t0) * 1e3)
        result = score(meta["expect"], session.scene.holding, outcome.verdict,
                       outcome.intention)
        if result == "infeasible":
            totals["infeasible"] += 1
            result = "correct"
        per_cat[meta["category"]][result] += 1
        totals[result] += 1
        if result != "correct":
            wrong.append({"id": meta["id"], "result": result, "say": meta["say"],
                          "expect": meta["expect"], "verdict": outcome.verdict.value,
                          "did": None if outcome.intention is None else outcome.intention.summary,
                          "reason": outcome.reason})
    n = len(files)

    def shares(c: Counter[str], k: int) -> dict[str, float]:
        return {key: round(c[key] / k, 4) for key in ("correct", "asked", "refused", "wrong")}

    return {
        "corpus": str(corpus), "planner": planner_name, "items": n,
        **shares(totals, n),
        "counts": dict(totals),
        "correct_but_infeasible": totals["infeasible"],
        "understanding_ms_p50": round(_percentile(stage_ms, 50), 3),
        "understanding_ms_p95": round(_percentile(stage_ms, 95), 3),
        "latency_ms_p50": round(_percentile(total_ms, 50), 2),
        "latency_ms_p95": round(_percentile(total_ms, 95), 2),
        "latency_ms_mean": round(statistics.fmean(total_ms), 2),
        "per_category": {cat: {"n": sum(c.values()), **shares(c, sum(c.values()))}
                         for cat, c in sorted(per_cat.items())},
        "not_correct": wrong,
    }
