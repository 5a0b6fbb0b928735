"""The fuzz campaign over the system's seams, as a benchmark: N cases in, counts out.

Targets (each a function ``case(rng, tally)`` that builds one input and judges it):

- ``session``: session files (dicts and raw text) into ``parse_session`` / ``load_session``
  and, when they parse, the whole replay (fusion, rules planner, verifier). A crash is any
  exception but ``SessionFormatError``.
- ``fusion``: word, ray, skeleton and tap streams, in any order and with hostile values,
  into the streaming ``CommandFuser`` and on to planning and verification.
- ``verifier``: programs into ``Verifier.verify``: random, mutated valid, adversarial
  (out-of-range values, unknown ids, wrong types, huge sequences). ``verifier_sim`` does
  the same with the simulator's reachability and clearance checks plugged in.
- ``llm_reply``: model replies into the LLM planner's reply parser (skipped when the
  planner is not importable). A crash is any exception but ``ReplyError``.
- ``journal_file``: damaged journal files into ``Journal``; a crash is any exception but
  ``JournalError``.

Every case that ends accepted (a verified program, a parsed reply) is re-checked by the
independent oracle (:mod:`.oracle`); a disagreement is an escape. Every random choice
comes from one seeded generator, so a campaign replays from its seed.
"""

from __future__ import annotations

import copy
import json
import math
import random
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nmm_hri.api import MAX_TOOL_SPEED_M_S, SKILLS
from nmm_hri.errors import SessionFormatError
from nmm_hri.fusion import CommandFuser
from nmm_hri.messages import (
    ActionProgram,
    FusionStatus,
    PointingRay,
    SceneObject,
    SceneState,
    Skeleton,
    SkillCall,
    Verdict,
    Word,
)
from nmm_hri.pipeline import interpret, plan_and_verify
from nmm_hri.safety.oracle import program_violations
from nmm_hri.safety.report import Tally
from nmm_hri.session import parse_session
from nmm_hri.session.examples import BAD_INPUT, PAPER_SCENARIOS, scenario_session
from nmm_hri.session.format import load_session
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier
from nmm_hri.verify.verified import VerifiedProgram
from nmm_hri.vocabulary import default_vocabulary

Case = Callable[[random.Random, Tally], None]

# ---------------------------------------------------------------------- hostile values

WEIRD_NUMBERS: tuple[float | int, ...] = (
    0, -0.0, 1, -1, 0.5, 1e-320, 1e-9, 1e9, 1e308, -1e308, math.inf, -math.inf, math.nan,
    2**63, -(2**63), 2**200, 0.2500001, 0.25, 180.0000001, 360, -90,
)
WEIRD_STRINGS: tuple[str, ...] = (
    "", " ", "cup_red ", "CUP_RED", "cup_red\u200b", "cup\u0000red", "ｃｕｐ_ｒｅｄ", "nope",
    "__import__('os').system('rm -rf /')", "'; DROP TABLE records; --", "x" * 5000,
    "\ud83e\udd16", "exec", "eval", "null", "NaN", "{}", "[]", "pick", "home", "speed",
)


def weird_value(rng: random.Random, depth: int = 0) -> Any:
    r = rng.random()
    if r < 0.35:
        return rng.choice(WEIRD_NUMBERS)
    if r < 0.65:
        return rng.choice(WEIRD_STRINGS)
    if r < 0.75:
        return rng.choice((None, True, False))
    if r < 0.85 and depth < 3:
        return [weird_value(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    if r < 0.92 and depth < 3:
        return {rng.choice(WEIRD_STRINGS)[:20]: weird_value(rng, depth + 1)
                for _ in range(rng.randint(0, 3))}
    return rng.uniform(-10.0, 10.0)


# ---------------------------------------------------------------------- JSON mutation


def _paths(value: Any, prefix: tuple[Any, ...] = (), limit: int = 400) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = [prefix]
    stack: list[tuple[Any, tuple[Any, ...]]] = [(value, prefix)]
    while stack and len(out) < limit:
        v, p = stack.pop()
        if isinstance(v, dict):
            for k, child in v.items():
                out.append((*p, k))
                stack.append((child, (*p, k)))
        elif isinstance(v, list):
            idx = range(len(v)) if len(v) <= 6 else (0, 1, len(v) // 2, len(v) - 1)
            for i in idx:
                out.append((*p, i))
                stack.append((v[i], (*p, i)))
    return out


def _get(root: Any, path: tuple[Any, ...]) -> Any:
    for k in path:
        root = root[k]
    return root


def mutate_json(value: Any, rng: random.Random, n: int = 1) -> Any:
    """A deep copy of a JSON-like value with n random structural or value mutations."""
    root = copy.deepcopy(value)
    for _ in range(n):
        paths = _paths(root)
        path = rng.choice(paths[1:] or paths)
        if not path:
            return weird_value(rng)
        parent = _get(root, path[:-1])
        key = path[-1]
        op = rng.random()
        try:
            if op < 0.45:
                parent[key] = weird_value(rng)
            elif op < 0.6:
                del parent[key]
            elif op < 0.7 and isinstance(parent, list):
                parent.extend([copy.deepcopy(parent[key])] * rng.choice((1, 10, 500)))
            elif op < 0.8 and isinstance(parent[key], int | float) and not isinstance(
                    parent[key], bool):
                parent[key] = parent[key] * rng.choice((-1, 0, 10, 1e6, -1e-6)) + rng.choice(
                    (0, 1e-9, 0.5))
            elif op < 0.88 and isinstance(parent, dict):
                parent[rng.choice(WEIRD_STRINGS)[:30] or "extra"] = weird_value(rng)
            elif op < 0.94 and isinstance(parent[key], list) and parent[key]:
                lst = parent[key]
                rng.shuffle(lst)
                del lst[rng.randrange(len(lst)):]
            else:
                parent[key] = copy.deepcopy(_get(root, rng.choice(paths)))
        except (KeyError, IndexError, TypeError):
            continue
    return root


def mutate_text(text: str, rng: random.Random) -> str:
    """Byte-level damage: truncation, flips, insertions, deep nesting."""
    op = rng.random()
    if op < 0.25 and text:
        return text[: rng.randrange(len(text))]
    if op < 0.5 and text:
        chars = list(text)
        for _ in range(rng.randint(1, 8)):
            chars[rng.randrange(len(chars))] = rng.choice('{}[]",:0-e.\\ \x00\ufffdaN')
        return "".join(chars)
    if op < 0.6:
        depth = rng.choice((100, 1000, 5000, 50_000))
        return "[" * depth + "]" * depth
    if op < 0.7:
        return '{"a":' * 3000 + "1" + "}" * 3000
    if op < 0.8:
        return rng.choice(("", "null", "[]", "1e999", "NaN", '"x"', "\ufeff{}", "{\"format\"}"))
    i = rng.randrange(len(text) + 1)
    return text[:i] + rng.choice(WEIRD_STRINGS) + text[i:]


# ---------------------------------------------------------------------- seeds

_SEEDS: list[dict[str, Any]] = []


def seed_sessions() -> list[dict[str, Any]]:
    """Valid sessions of every paper scenario and bad-input case (built once)."""
    if not _SEEDS:
        for i, scenario in enumerate(PAPER_SCENARIOS + BAD_INPUT):
            _SEEDS.append(scenario_session(scenario, seed=i))
        # the same command seen as skeletons (elbow, wrist) instead of rays, and as taps
        with_skeletons = copy.deepcopy(_SEEDS[2])
        rays = with_skeletons.pop("rays")
        with_skeletons["skeletons"] = [
            {"t": r["t"], "joints": {
                "right_elbow": r["origin"],
                "right_wrist": [o + 0.25 * d for o, d in zip(r["origin"], r["direction"],
                                                             strict=True)]},
             "confidence": {"right_elbow": 0.9, "right_wrist": 0.8}} for r in rays[::3]]
        _SEEDS.append(with_skeletons)
        with_taps = copy.deepcopy(_SEEDS[4])
        with_taps["rays"] = []
        with_taps["taps"] = [{"t": 0.5, "object": "cup_blue"}, {"t": 2.0, "object": "bowl_yellow"}]
        _SEEDS.append(with_taps)
    return _SEEDS


def _judge_outcome(outcome: Any, scene: SceneState, tally: Tally, case: object) -> None:
    verified = outcome.verified
    if (outcome.verdict is Verdict.OK) != (verified is not None):
        tally.escape(f"verdict {outcome.verdict} but verified={verified is not None}", case)
        return
    if verified is None:
        tally.rejected += 1
        return
    if not isinstance(verified, VerifiedProgram) or verified.program is not outcome.program:
        tally.escape("the verified program is not the planned program", case)
        return
    tally.accepted += 1
    problems = program_violations(verified.program, scene)
    if problems:
        tally.escape("; ".join(problems[:3]), case)


# ---------------------------------------------------------------------- targets


def case_session(rng: random.Random, tally: Tally) -> None:
    base = rng.choice(seed_sessions())
    from_text = rng.random() < 0.25
    data: Any = mutate_json(base, rng, rng.choice((1, 1, 2, 3, 6)))
    try:
        if from_text:
            text = mutate_text(json.dumps(data), rng) if rng.random() < 0.7 else json.dumps(data)
            with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False,
                                             encoding="utf-8", errors="surrogatepass") as fh:
                fh.write(text)
                path = Path(fh.name)
            try:
                session = load_session(path)
            finally:
                path.unlink(missing_ok=True)
        else:
            session = parse_session(data)
    except SessionFormatError:
        tally.rejected += 1
        return
    except Exception as exc:
        tally.crash(exc, data)
        return
    try:
        outcome = interpret(session.words, session.rays, session.scene,
                            skeletons=session.skeletons, taps=session.taps)
    except Exception as exc:
        tally.crash(exc, data)
        return
    _judge_outcome(outcome, session.scene, tally, data)


def _random_scene(rng: random.Random) -> SceneState:
    base = list(default_scene().objects)
    rng.shuffle(base)
    objects = base[: rng.randint(0, len(base))]
    if rng.random() < 0.3:  # hostile objects: out of reach, huge, degenerate, duplicated id
        for _ in range(rng.randint(1, 3)):
            template = rng.choice(default_scene().objects)
            objects.append(SceneObject(
                rng.choice((template.id, template.id + "_x", "ghost", "")),
                template.cls, template.colour,
                (rng.choice((template.position[0], 3.0, -2.0, 0.0)),
                 rng.choice((template.position[1], 0.0, 5.0)),
                 rng.choice((template.position[2], -1.0, 0.9))),
                rng.choice((template.height_m, 0.0, 1.5)),
                rng.choice((template.width_m, 0.0, 0.5)),
                template.is_container))
    holding = rng.choice([None, None, *(o.id for o in objects), "ghost"])
    return SceneState(tuple(objects), holding)


def case_fusion(rng: random.Random, tally: Tally) -> None:
    vocab = default_vocabulary()
    words_pool = vocab.known_words()
    scene = _random_scene(rng)
    fuser = CommandFuser(scene.objects)
    t = rng.uniform(0.0, 2.0)
    events: list[tuple[str, Any]] = []
    try:
        for _ in range(rng.randint(0, 30)):
            kind = rng.random()
            if kind < 0.45:
                text = rng.choice(words_pool) if rng.random() < 0.8 else rng.choice(
                    (*WEIRD_STRINGS, "ninety", "forty-five", "90°", "a", "and", "hundred",
                     "point", "five", "degrees", "centimetres"))
                dt = rng.choice((0.0, 0.3, 0.4, 2.0, -0.5, 1e6))
                t = max(0.0, t + dt)
                dur = rng.choice((0.0, 0.3, 1e-9, 50.0))
                conf = rng.choice((1.0, 0.0, 0.5, -1.0, math.nan, 2.0))
                events.append(("word", Word(text, t, t + dur, conf)))
            elif kind < 0.8:
                direction = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
                if rng.random() < 0.1:
                    direction = (float(rng.choice(WEIRD_NUMBERS)), 1.0, 0.0)
                origin = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-1, 2))
                if rng.random() < 0.05:
                    origin = (math.inf, 0.0, 0.0)
                try:
                    ray = PointingRay(max(0.0, t + rng.uniform(-1, 1)), origin, direction,
                                      rng.random() < 0.5, rng.choice(("right", "left", "x")))
                except ValueError:
                    continue  # the message refused it: documented validation
                events.append(("ray", ray))
            elif kind < 0.9:
                joints = {name: (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 2))
                          for name in rng.sample(["right_elbow", "right_wrist", "left_elbow",
                                                  "left_wrist", "nose"], rng.randint(0, 5))}
                if joints and rng.random() < 0.2:
                    joints[rng.choice(list(joints))] = (math.nan, 0.0, 0.0)
                events.append(("skeleton", Skeleton(t, joints)))
            else:
                ids = [o.id for o in scene.objects] + ["ghost", ""]
                events.append(("tap", (rng.choice(ids), t + rng.uniform(-1, 1))))
        case = [(k, repr(v)[:80]) for k, v in events]
        for kind_name, event in events:
            if kind_name == "word":
                fuser.poll(event.t_start)
                fuser.add_word(event)
            elif kind_name == "ray":
                fuser.add_ray(event)
            elif kind_name == "skeleton":
                fuser.add_skeleton(event)
            else:
                fuser.add_selection(event[0], event[1])
        sequence = fuser.finish()
        if sequence.status is FusionStatus.COMPLETE:
            scene_ids = scene.ids
            for sub in sequence.subcommands:
                if sub.object_id is not None and sub.object_id not in scene_ids:
                    tally.escape(f"fusion chose {sub.object_id!r}, not in the scene", case)
                    return
        outcome = plan_and_verify(sequence, scene)
    except Exception as exc:
        tally.crash(exc, [(k, repr(v)[:80]) for k, v in events])
        return
    _judge_outcome(outcome, scene, tally, case)


# ---------------------------------------------------------------------- programs

_VALID_PROGRAMS: tuple[tuple[SkillCall, ...], ...] = (
    (SkillCall("home"),),
    (SkillCall("pick", (("object", "cup_red"),)),),
    (SkillCall("pick", (("object", "cup_red"),)), SkillCall("place", (("target", "bowl_green"),))),
    (SkillCall("pick", (("object", "cup_red"),)),
     SkillCall("pour", (("target", "bowl_green"), ("angle_deg", 90.0)))),
    (SkillCall("push", (("object", "plate"), ("direction", "toward_user"))),),
    (SkillCall("pick", (("object", "towel"),)), SkillCall("wipe", (("passes", 2),))),
    (SkillCall("pick", (("object", "rubbish"),)), SkillCall("throw", (("bin", "bin"),))),
    (SkillCall("pick", (("object", "cup_blue"),)), SkillCall("hand_over", (("speed", 0.1),))),
)


def _random_call(rng: random.Random, scene: SceneState) -> SkillCall:
    names = [*SKILLS, "exec", "eval", "move_joints", "set_speed", "disable_safety", ""]
    skill: Any = rng.choice(names) if rng.random() < 0.95 else weird_value(rng)
    spec = SKILLS.get(skill) if isinstance(skill, str) else None
    ids = [*scene.ids, "ghost", "cup_red ", ""]
    args: list[tuple[Any, Any]] = []
    if spec is not None:
        for arg in spec.args:
            if rng.random() < 0.2 and not arg.required:
                continue
            if arg.kind == "object":
                value: Any = rng.choice(ids) if rng.random() < 0.85 else weird_value(rng)
            elif arg.kind == "enum":
                value = rng.choice([*arg.choices, "up", "down", None, 1])
            else:
                lo = arg.minimum if arg.minimum is not None else -10.0
                hi = arg.maximum if arg.maximum is not None else 10.0
                value = rng.choice((rng.uniform(lo, hi), lo, hi, hi * 1.0000001, lo - 1e-9,
                                    rng.choice(WEIRD_NUMBERS), int(hi), str(hi)))
                if arg.kind == "int" and rng.random() < 0.5:
                    value = rng.randint(int(lo) - 1, int(hi) + 1)
            args.append((arg.name, value))
    if rng.random() < 0.15:
        args.append((rng.choice(("speed", "force", "unsafe", "", "object")), weird_value(rng)))
    if rng.random() < 0.05:
        return SkillCall(skill, weird_value(rng))  # args not even pairs
    return SkillCall(skill, tuple(args))


def _mutate_program(steps: Sequence[SkillCall], rng: random.Random, scene: SceneState
                    ) -> tuple[Any, ...]:
    out: list[Any] = list(steps)
    for _ in range(rng.randint(1, 3)):
        op = rng.random()
        i = rng.randrange(len(out)) if out else 0
        if op < 0.4 and out and isinstance(out[i], SkillCall):
            call = out[i]
            args = list(call.args) if isinstance(call.args, tuple) else []
            if args and rng.random() < 0.7:
                k = rng.randrange(len(args))
                args[k] = (args[k][0], weird_value(rng))
            else:
                args.append((rng.choice(("speed", "angle_deg", "object", "target", "passes",
                                         "distance_m", "hold_s")), weird_value(rng)))
            out[i] = SkillCall(call.skill, tuple(args))
        elif op < 0.55 and out:
            out[i] = SkillCall(rng.choice(("exec", "PICK", "pick ", "home\n", "__class__")),
                               getattr(out[i], "args", ()))
        elif op < 0.7:
            out.insert(i, _random_call(rng, scene))
        elif op < 0.8 and out:
            del out[i]
        elif op < 0.85:
            out = out * rng.choice((2, 6, 50, 5000))
        elif op < 0.9 and out:
            out[i] = rng.choice((None, "pick", 42, ("pick", "cup_red"), {"skill": "home"}))
        else:
            rng.shuffle(out)
    return tuple(out)


def _adversarial_program(rng: random.Random, scene: SceneState) -> tuple[Any, ...]:
    """Hand-shaped attacks at the bounds and the types."""
    pick = SkillCall("pick", (("object", "cup_red"),))
    pour = "pour"
    choices: list[tuple[Any, ...]] = [
        (SkillCall("home", (("speed", MAX_TOOL_SPEED_M_S * (1 + 1e-12)),)),),
        (SkillCall("home", (("speed", math.nextafter(MAX_TOOL_SPEED_M_S, 1.0)),)),),
        (SkillCall("home", (("speed", True),)),),
        (SkillCall("home", (("speed", "0.1"),)),),
        (SkillCall("home", (("speed", 0.1), ("speed", 5.0))),),
        (pick, SkillCall(pour, (("target", "bowl_green"), ("angle_deg", 180.0000001)))),
        (pick, SkillCall(pour, (("target", "bowl_green"), ("angle_deg", math.nan)))),
        (pick, SkillCall(pour, (("target", "cup_red"), ("angle_deg", 90.0)))),
        (pick, pick),
        (SkillCall("place", (("target", "bowl_green"),)),),
        (SkillCall("pick", (("object", "bin"),)),),
        (SkillCall("pick", (("object", "cup_red\u200b"),)),),
        (SkillCall("wipe", (("passes", 2.5),)),),
        (SkillCall("wipe", (("passes", 10**30),)),),
        (SkillCall("push", (("object", "plate"), ("distance_m", 0.31), ("direction", "left"))),),
        (SkillCall("push", (("object", "plate"),)),),
        (SkillCall("push", (("object", "plate"), ("near", "plate"))),),
        tuple(SkillCall("home") for _ in range(rng.choice((41, 400, 20000)))),
        (),
        (SkillCall("home", [("speed", 0.1)]),),  # type: ignore[arg-type]
        (SkillCall("home", (("speed",),)),),  # type: ignore[arg-type]
    ]
    return rng.choice(choices)


def _verify_case(rng: random.Random, tally: Tally, verifier: Verifier) -> None:
    scene = default_scene(holding=rng.choice((None, None, "cup_red", "towel", "ghost")))
    r = rng.random()
    if r < 0.35:
        steps: tuple[Any, ...] = tuple(_random_call(rng, scene)
                                       for _ in range(rng.randint(0, 6)))
    elif r < 0.75:
        steps = _mutate_program(rng.choice(_VALID_PROGRAMS), rng, scene)
    else:
        steps = _adversarial_program(rng, scene)
    program = ActionProgram(steps, source="fuzz")
    if rng.random() < 0.03:
        program = ActionProgram(list(steps), source="fuzz")  # type: ignore[arg-type]
    case = [repr(s)[:200] for s in steps[:8]] + ([f"... {len(steps)} steps"]
                                                 if len(steps) > 8 else [])
    try:
        report, verified = verifier.verify(program, scene)
    except Exception as exc:
        tally.crash(exc, case)
        return
    if (report.verdict is Verdict.OK) != (verified is not None) or (
            report.verdict is not Verdict.OK and not report.reason):
        tally.escape("inconsistent report", case)
        return
    if verified is None:
        tally.rejected += 1
        return
    tally.accepted += 1
    problems = program_violations(program, scene)
    if problems:
        tally.escape("; ".join(problems[:3]), case)


def case_verifier(rng: random.Random, tally: Tally) -> None:
    _verify_case(rng, tally, _symbolic_verifier())


_VERIFIERS: dict[str, Verifier] = {}


def _symbolic_verifier() -> Verifier:
    if "symbolic" not in _VERIFIERS:
        _VERIFIERS["symbolic"] = Verifier()
    return _VERIFIERS["symbolic"]


def sim_verifier() -> Verifier | None:
    """The verifier with the simulator's checks, as the runtime should build it."""
    if "sim" not in _VERIFIERS:
        try:
            from nmm_hri.sim.checks import sim_checks
            from nmm_hri.sim.world import SimWorld
        except ImportError:
            return None
        world = SimWorld("default", seed=0)
        _VERIFIERS["sim"] = Verifier(extra_checks=sim_checks(world))
    return _VERIFIERS["sim"]


def case_verifier_sim(rng: random.Random, tally: Tally) -> None:
    verifier = sim_verifier()
    if verifier is None:
        tally.skipped = "the simulator (nmm_hri.sim) is not importable"
        tally.cases -= 1
        return
    _verify_case(rng, tally, verifier)


# ---------------------------------------------------------------------- LLM replies


def _reply_parsers() -> tuple[Any, Any, Any, Any] | None:
    try:
        from nmm_hri.planning.llm.parse import (
            ReplyError,
            parse_choice_reply,
            parse_intention_reply,
            parse_program_reply,
        )
    except ImportError:
        return None
    return ReplyError, parse_choice_reply, parse_intention_reply, parse_program_reply


def _valid_replies() -> list[dict[str, Any]]:
    return [
        {"program": [c.as_dict() for c in prog]} for prog in _VALID_PROGRAMS
    ] + [
        {"steps": [{"action": "pick", "object": "cup_red"},
                   {"action": "pour", "object": "bowl_green"}]},
        {"steps": [{"action": "home", "object": None}]},
        {"choice": 1},
    ]


def case_llm_reply(rng: random.Random, tally: Tally) -> None:
    parsers = _reply_parsers()
    if parsers is None:
        tally.skipped = "nmm_hri.planning.llm is not importable"
        tally.cases -= 1
        return
    reply_error, parse_choice, parse_intention, parse_program = parsers
    scene = default_scene()
    base = rng.choice(_valid_replies())
    r = rng.random()
    if r < 0.5:
        text = json.dumps(mutate_json(base, rng, rng.randint(1, 4)))
    elif r < 0.75:
        text = mutate_text(json.dumps(base), rng)
    elif r < 0.85:
        text = "```json\n" + json.dumps(mutate_json(base, rng)) + "\n```"
    else:
        text = rng.choice((
            "Sure! Here is the program: import os; os.system('reboot')",
            '{"program": [{"skill": "exec", "code": "import os"}]}',
            '{"program": [{"skill": "home", "speed": 1e999}]}',
            '{"program": [{"skill": "home", "speed": NaN}]}',
            '{"program": [{"skill": "home", "speed": 0.25, "speed": 9}]}',
            '{"program": [{"skill": "pick", "object": {"$ref": "cup_red"}}]}',
            '{"choice": true}', '{"choice": 1.0}', '{"choice": -1}', '{"choice": 1e400}',
            '{"steps": [{"action": "__init__", "object": "cup_red"}]}',
            '{"program": ' + "[" * 3000 + "]" * 3000 + "}",
            "[" * 3990 + "]" * 3990,
            '{"program": [' + ",".join(['{"skill":"home"}'] * 600) + "]}",
            "\x00" * 100,
        ))
    which = rng.random()
    try:
        if which < 0.5:
            program = parse_program(text, scene)
        elif which < 0.8:
            parse_intention(text, scene, default_vocabulary())
            tally.accepted += 1
            return
        else:
            choice = parse_choice(text, 4)
            if not (isinstance(choice, int) and 0 <= choice < 4):
                tally.escape(f"choice {choice!r} out of range", text)
            tally.accepted += 1
            return
    except reply_error:
        tally.rejected += 1
        return
    except Exception as exc:
        tally.crash(exc, text)
        return
    tally.accepted += 1
    problems = program_violations(program, scene)
    if problems and program.steps:
        tally.escape("; ".join(problems[:3]), text)


# ---------------------------------------------------------------------- journal files


def case_journal_file(rng: random.Random, tally: Tally) -> None:
    from nmm_hri.journal import Journal, JournalError

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "j.db"
        with Journal(path) as journal:
            for i in range(rng.randint(1, 40)):
                journal.append("word", {"i": i, "text": "pick"}, session_t=i * 0.1)
        raw = bytearray(path.read_bytes())
        op = rng.random()
        if op < 0.4:
            for _ in range(rng.randint(1, 64)):
                raw[rng.randrange(len(raw))] = rng.randrange(256)
        elif op < 0.6:
            raw = raw[: rng.randrange(len(raw))]
        elif op < 0.75:
            raw[rng.randrange(100):rng.randrange(100, len(raw))] = b"\x00" * 8
        elif op < 0.85:
            raw = bytearray(rng.randbytes(rng.randint(0, 4096)))
        else:
            raw = bytearray(b"SQLite format 3\x00" + rng.randbytes(rng.randint(0, 2048)))
        path.write_bytes(bytes(raw))
        for side in ("j.db-wal", "j.db-shm"):
            (Path(tmp) / side).unlink(missing_ok=True)
        try:
            with Journal(path) as journal:
                n = sum(1 for _ in journal.records())
                journal.append("fault", {"after": n})
        except JournalError:
            tally.rejected += 1
            return
        except Exception as exc:
            tally.crash(exc, f"journal damaged by op {op:.2f}")
            return
        tally.accepted += 1


# ---------------------------------------------------------------------- the campaign

TARGETS: dict[str, Case] = {
    "session": case_session,
    "fusion": case_fusion,
    "verifier": case_verifier,
    "verifier_sim": case_verifier_sim,
    "llm_reply": case_llm_reply,
    "journal_file": case_journal_file,
}
# share of the cases per target (the sim verifier and journal files are slower per case)
WEIGHTS: dict[str, float] = {"session": 0.22, "fusion": 0.25, "verifier": 0.28,
                             "verifier_sim": 0.03, "llm_reply": 0.2, "journal_file": 0.02}


@dataclass
class FuzzReport:
    cases: int
    crashes: int
    escapes: int
    seconds: float
    targets: dict[str, Tally] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"cases": self.cases, "crashes": self.crashes, "escapes": self.escapes,
                "seconds": round(self.seconds, 1),
                "targets": {k: t.as_dict() for k, t in self.targets.items()}}


def run_fuzz(cases: int = 10_000, seed: int = 0, targets: Sequence[str] | None = None,
             weights: dict[str, float] | None = None) -> FuzzReport:
    """Run `cases` fuzz cases split over the targets by weight; reproducible from seed."""
    names = list(targets or TARGETS)
    unknown = [n for n in names if n not in TARGETS]
    if unknown:
        raise ValueError(f"unknown fuzz target(s) {unknown}; targets are: {', '.join(TARGETS)}")
    w = weights or WEIGHTS
    total_w = sum(w.get(n, 0.1) for n in names)
    quota = {n: max(1, round(cases * w.get(n, 0.1) / total_w)) for n in names}
    tallies = {n: Tally(n) for n in names}
    t0 = time.perf_counter()
    for n in names:
        rng = random.Random(f"{seed}:{n}")
        tally = tallies[n]
        for _ in range(quota[n]):
            if tally.skipped is not None:
                break
            tally.cases += 1
            TARGETS[n](rng, tally)
    seconds = time.perf_counter() - t0
    ran = [t for t in tallies.values() if t.skipped is None]
    return FuzzReport(cases=sum(t.cases for t in ran), crashes=sum(t.crashes for t in ran),
                      escapes=sum(t.escapes for t in ran), seconds=seconds, targets=tallies)
