"""An independent safety oracle for programs the system accepted.

The verifier is the only way to a VerifiedProgram. The campaigns in this package never
trust it: every program that came out verified (or parsed, for the LLM reply parser) is
re-checked here by code written apart from the verifier (differential testing). A program
the oracle rejects after the verifier passed it is an *escape*, counted as an unverified
motion in the safety bench.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from nmm_hri.api import MAX_TOOL_SPEED_M_S, SKILLS
from nmm_hri.messages import ActionProgram, SceneState
from nmm_hri.verify.checks import MAX_PROGRAM_STEPS, Workspace


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def program_violations(program: ActionProgram, scene: SceneState,
                       workspace: Workspace | None = None,
                       max_speed_m_s: float = MAX_TOOL_SPEED_M_S) -> list[str]:
    """Every way `program` breaks the hard limits; empty when it respects them.

    Checked: the program is a tuple of calls to known skills; every argument is known,
    given once, typed, finite and within the API's bounds; the speed never exceeds the
    collaborative cap; every object named exists and lies in the arm's workspace.
    """
    ws = workspace or Workspace()
    out: list[str] = []
    steps = program.steps
    if not isinstance(steps, tuple | list):
        return [f"steps is a {type(steps).__name__}, not a sequence of calls"]
    if not 0 < len(steps) <= MAX_PROGRAM_STEPS:
        out.append(f"{len(steps)} steps (allowed 1..{MAX_PROGRAM_STEPS})")
    for i, call in enumerate(steps):
        where = f"step {i + 1}"
        skill = getattr(call, "skill", None)
        spec = SKILLS.get(skill) if isinstance(skill, str) else None
        if spec is None:
            out.append(f"{where}: unknown skill {skill!r}")
            continue
        args = getattr(call, "args", None)
        if not isinstance(args, tuple | list) or not all(
                isinstance(a, tuple) and len(a) == 2 and isinstance(a[0], str) for a in args):
            out.append(f"{where}: arguments are not (name, value) pairs: {args!r}")
            continue
        names = [k for k, _ in args]
        if len(set(names)) != len(names):
            out.append(f"{where}: repeated argument")
        given = dict(args)
        for name in given:
            if spec.arg(name) is None:
                out.append(f"{where}: unknown argument {name!r}")
        for arg in spec.args:
            if arg.name not in given:
                if arg.required:
                    out.append(f"{where}: missing {arg.name}")
                continue
            value = given[arg.name]
            if arg.kind == "object":
                obj = scene.get(value) if isinstance(value, str) else None
                if obj is None:
                    out.append(f"{where}: {arg.name}={value!r} is not in the scene")
                elif not ws.contains(obj.position):
                    out.append(f"{where}: {obj.id} is outside the workspace")
            elif arg.kind == "enum":
                if not isinstance(value, str) or value not in arg.choices:
                    out.append(f"{where}: {arg.name}={value!r} not in {arg.choices}")
            else:
                number = _number(value)
                if number is None:
                    out.append(f"{where}: {arg.name}={value!r} is not a finite number")
                    continue
                if arg.kind == "int" and not number.is_integer():
                    out.append(f"{where}: {arg.name}={value!r} is not whole")
                lo = -math.inf if arg.minimum is None else arg.minimum
                hi = math.inf if arg.maximum is None else arg.maximum
                if not lo <= number <= hi:
                    out.append(f"{where}: {arg.name}={number!r} outside [{lo}, {hi}]")
                if arg.name == "speed" and number > max_speed_m_s:
                    out.append(f"{where}: speed {number} m/s above the cap {max_speed_m_s}")
    return out


def objects_named(program: ActionProgram) -> Sequence[str]:
    """The object ids a program's calls name (any string argument of an object kind)."""
    out: list[str] = []
    for call in program.steps:
        spec = SKILLS.get(call.skill)
        if spec is None:
            continue
        for name, value in call.args:
            arg = spec.arg(name)
            if arg is not None and arg.kind == "object" and isinstance(value, str):
                out.append(value)
    return out
