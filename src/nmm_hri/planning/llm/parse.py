"""Parse a model's reply into typed data, or say exactly why not. Never exec, never eval.

Every reply is re-checked here even when decoding was constrained: a server may ignore the
schema, a cached reply may be stale, a reply may be garbage or an injection.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from nmm_hri.api import SKILLS, SkillSpec
from nmm_hri.errors import NmmHriError
from nmm_hri.messages import ActionProgram, ParamValue, SceneState, SkillCall
from nmm_hri.vocabulary import Vocabulary

MAX_REPLY_CHARS = 8000


class ReplyError(NmmHriError):
    """The model's reply is not a valid answer; the message says what was wrong."""


def _load_object(text: str) -> dict[str, Any]:
    if not isinstance(text, str):
        raise ReplyError(f"the reply is not text: {type(text).__name__}")
    if len(text) > MAX_REPLY_CHARS:
        raise ReplyError(f"the reply is {len(text)} characters; at most {MAX_REPLY_CHARS}")
    body = text.strip()
    if body.startswith("```"):  # a fenced block: keep what is inside
        body = body.strip("`").removeprefix("json").strip()
    try:
        value = json.loads(body)
    except json.JSONDecodeError as exc:
        raise ReplyError(f"the reply is not JSON ({exc.msg} at {exc.pos}): {body[:80]!r}"
                         ) from None
    except RecursionError:
        raise ReplyError("the reply nests JSON too deeply") from None
    if not isinstance(value, dict):
        raise ReplyError(f"the reply must be a JSON object, got {type(value).__name__}")
    return value


def parse_intention_reply(text: str, scene: SceneState, vocab: Vocabulary, max_steps: int = 8
                          ) -> tuple[tuple[str, str | None], ...]:
    """{"steps":[{"action","object"}...]} -> ((action, object id or None), ...)."""
    value = _load_object(text)
    steps = value.get("steps")
    if not isinstance(steps, list):
        raise ReplyError("the reply has no 'steps' list")
    if len(steps) > max_steps:
        raise ReplyError(f"the reply has {len(steps)} steps; at most {max_steps}")
    out: list[tuple[str, str | None]] = []
    for i, step in enumerate(steps):
        if not isinstance(step, dict):
            raise ReplyError(f"step {i + 1} is not an object")
        extra = set(step) - {"action", "object"}
        if extra:
            raise ReplyError(f"step {i + 1} has unknown keys: {', '.join(sorted(extra))}")
        action = step.get("action")
        if not isinstance(action, str) or action not in vocab.actions:
            known = ", ".join(sorted(vocab.actions))
            raise ReplyError(f"step {i + 1}: {action!r} is not an action (actions: {known})")
        obj = step.get("object")
        if obj is not None and (not isinstance(obj, str) or scene.get(obj) is None):
            known = ", ".join(sorted(scene.ids))
            raise ReplyError(f"step {i + 1}: {obj!r} is not on the table (objects: {known})")
        out.append((action, obj))
    return tuple(out)


def parse_choice_reply(text: str, n_options: int) -> int:
    value = _load_object(text)
    choice = value.get("choice")
    if isinstance(choice, bool) or not isinstance(choice, int) or not 0 <= choice < n_options:
        raise ReplyError(f"'choice' must be an integer 0..{n_options - 1}, got {choice!r}")
    return choice


def _arg_value(skill: str, name: str, kind: str, value: Any, scene: SceneState,
               choices: tuple[str, ...], lo: float | None, hi: float | None) -> ParamValue:
    where = f"{skill}.{name}"
    if kind == "object":
        if not isinstance(value, str) or scene.get(value) is None:
            raise ReplyError(f"{where}: {value!r} is not an object on the table")
        return value
    if kind == "enum":
        if value not in choices:
            raise ReplyError(f"{where} must be one of {', '.join(choices)}, got {value!r}")
        return str(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ReplyError(f"{where} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ReplyError(f"{where} must be finite")
    if (lo is not None and number < lo) or (hi is not None and number > hi):
        raise ReplyError(f"{where} = {number:g} is outside [{lo}, {hi}]")
    if kind == "int":
        if not number.is_integer():
            raise ReplyError(f"{where} must be a whole number, got {value!r}")
        return int(number)
    return number


def parse_program_reply(text: str, scene: SceneState,
                        skills: Mapping[str, SkillSpec] = SKILLS, max_steps: int = 8,
                        source: str = "llm") -> ActionProgram:
    """{"program":[{"skill": ..., <args>}...]} -> ActionProgram, typed and bounded."""
    value = _load_object(text)
    calls = value.get("program")
    if not isinstance(calls, list):
        raise ReplyError("the reply has no 'program' list")
    if len(calls) > max_steps:
        raise ReplyError(f"the program has {len(calls)} steps; at most {max_steps}")
    out: list[SkillCall] = []
    for i, call in enumerate(calls):
        if not isinstance(call, dict):
            raise ReplyError(f"step {i + 1} is not an object")
        name = call.get("skill")
        spec = skills.get(name) if isinstance(name, str) else None
        if spec is None:
            raise ReplyError(f"step {i + 1}: {name!r} is not a skill "
                             f"(skills: {', '.join(sorted(skills))})")
        args: list[tuple[str, ParamValue]] = []
        for key, raw in call.items():
            if key == "skill":
                continue
            arg = spec.arg(key)
            if arg is None:
                raise ReplyError(f"step {i + 1} ({name}): unknown argument {key!r}")
            if raw is None and not arg.required:
                continue
            args.append((key, _arg_value(spec.name, key, arg.kind, raw, scene, arg.choices,
                                         arg.minimum, arg.maximum)))
        missing = [a.name for a in spec.args if a.required and a.name not in dict(args)]
        if missing:
            raise ReplyError(f"step {i + 1} ({name}) needs {', '.join(missing)}")
        out.append(SkillCall(spec.name, tuple(args)))
    return ActionProgram(tuple(out), source=source)
