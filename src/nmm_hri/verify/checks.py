"""Verifier checks. Each takes the program and the scene, returns typed results with reasons.

A check never raises on bad input: anything malformed is a failed result.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from nmm_hri.api import GRIPPER_MAX_OPENING_M, SKILLS, ArgSpec
from nmm_hri.messages import (
    ActionProgram,
    CheckResult,
    SceneObject,
    SceneState,
    SkillCall,
    Verdict,
)
from nmm_hri.vocabulary import Vocabulary

Check = Callable[[ActionProgram, SceneState], list[CheckResult]]

MAX_PROGRAM_STEPS = 40


@dataclass(frozen=True)
class Workspace:
    """Where the UR3e may act, in the base frame (its reach is 0.50 m)."""

    min_radius_m: float = 0.15  # closer is inside the base's own footprint / singular
    max_radius_m: float = 0.48
    min_z_m: float = -0.05
    max_z_m: float = 0.45

    def contains(self, p: Sequence[float]) -> bool:
        r = math.hypot(p[0], p[1])
        return self.min_radius_m <= r <= self.max_radius_m and self.min_z_m <= p[2] <= self.max_z_m


def _fail(check: str, i: int | None, reason: str,
          severity: Verdict = Verdict.REJECTED) -> CheckResult:
    return CheckResult(check, False, reason, i, severity)


def check_length(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
    n = len(program.steps)
    if n == 0:
        return [_fail("length", None, "the program is empty: there is nothing to do",
                      Verdict.CLARIFY)]
    if n > MAX_PROGRAM_STEPS:
        return [_fail("length", None, f"the program has {n} steps; at most "
                      f"{MAX_PROGRAM_STEPS} are allowed")]
    return [CheckResult("length", True)]


def _arg_problem(spec: ArgSpec, value: object, scene: SceneState) -> str | None:
    if spec.kind == "object":
        if not isinstance(value, str):
            return f"{spec.name} must be an object id, got {value!r}"
        if scene.get(value) is None:
            known = ", ".join(sorted(scene.ids)) or "none"
            return f"{spec.name} {value!r} is not on the table (objects: {known})"
        return None
    if spec.kind == "enum":
        if value not in spec.choices:
            return f"{spec.name} must be one of {', '.join(spec.choices)}, got {value!r}"
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"{spec.name} must be a number, got {value!r}"
    if spec.kind == "int" and not float(value).is_integer():
        return f"{spec.name} must be a whole number, got {value!r}"
    number = float(value)
    if not math.isfinite(number):
        return f"{spec.name} must be finite, got {value!r}"
    lo = spec.minimum if spec.minimum is not None else -math.inf
    hi = spec.maximum if spec.maximum is not None else math.inf
    if not lo <= number <= hi:
        unit = f" {spec.unit}" if spec.unit else ""
        return (f"{spec.name} must be between {lo:g} and {hi:g}{unit}, "
                f"you asked for {number:g}{unit}")
    return None


def check_skills_and_args(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
    results: list[CheckResult] = []
    for i, call in enumerate(program.steps):
        spec = SKILLS.get(call.skill) if isinstance(call.skill, str) else None
        if spec is None:
            known = ", ".join(sorted(SKILLS))
            results.append(_fail("known_skill", i, f"step {i + 1}: {call.skill!r} is not a "
                                 f"skill the robot has (skills: {known})"))
            continue
        names = [k for k, _ in call.args]
        if len(set(names)) != len(names):
            results.append(_fail("arguments", i,
                                 f"step {i + 1} ({call.skill}) repeats an argument"))
        given = dict(call.args)
        for key in given:
            if spec.arg(key) is None:
                results.append(_fail("arguments", i, f"step {i + 1} ({call.skill}) has an "
                                     f"unknown argument {key!r}"))
        for arg in spec.args:
            if arg.name not in given:
                if arg.required:
                    results.append(_fail("arguments", i, f"step {i + 1} ({call.skill}) needs "
                                         f"{arg.name}"))
                continue
            problem = _arg_problem(arg, given[arg.name], scene)
            if problem:
                results.append(_fail("arguments", i, f"step {i + 1} ({call.skill}): {problem}"))
    return results or [CheckResult("known_skill", True), CheckResult("arguments", True)]


def make_precondition_check(vocab: Vocabulary) -> Check:
    """Simulate what is held through the program and check each skill's preconditions."""

    def container(obj: SceneObject | None) -> bool:
        return obj is not None and (obj.is_container or vocab.is_container_class(obj.cls))

    def surface(obj: SceneObject | None) -> bool:
        return obj is not None and vocab.is_surface_class(obj.cls)

    def check_preconditions(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        results: list[CheckResult] = []
        holding = scene.holding
        for i, call in enumerate(program.steps):
            spec = SKILLS.get(call.skill) if isinstance(call.skill, str) else None
            if spec is None:
                return results  # reported by check_skills_and_args; state is unknown after
            where = f"step {i + 1} ({call.skill})"
            held = scene.get(holding) if holding else None
            if spec.needs_held is True and holding is None:
                results.append(_fail("preconditions", i, f"{where}: the gripper holds nothing"))
            if spec.needs_held is False and holding is not None:
                results.append(_fail("preconditions", i,
                                     f"{where}: the gripper still holds {holding}"))

            def obj(name: str, call: SkillCall = call) -> SceneObject | None:
                value = call.arg(name)
                return scene.get(value) if isinstance(value, str) else None

            if call.skill == "pick":
                o = obj("object")
                if o is not None and o.width_m > GRIPPER_MAX_OPENING_M:
                    results.append(_fail("preconditions", i, f"{where}: {o.id} is "
                                         f"{o.width_m * 100:.0f} cm wide; the gripper opens to "
                                         f"{GRIPPER_MAX_OPENING_M * 100:.1f} cm"))
                if o is not None and o.cls in ("bin", "table"):
                    results.append(_fail("preconditions", i,
                                         f"{where}: a {o.cls} cannot be picked"))
                holding = o.id if o else holding
            elif call.skill in ("place", "pour", "throw"):
                key = {"place": "target", "pour": "target", "throw": "bin"}[call.skill]
                target = obj(key)
                if target is not None and held is not None and target.id == held.id:
                    results.append(_fail("preconditions", i, f"{where}: cannot put {held.id} "
                                         "into itself"))
                elif call.skill == "pour":
                    if held is not None and not container(held):
                        results.append(_fail("preconditions", i, f"{where}: {held.id} is a "
                                             f"{held.cls}, nothing can be poured from it"))
                    if target is not None and not container(target):
                        results.append(_fail("preconditions", i, f"{where}: {target.id} is a "
                                             f"{target.cls}, it cannot be poured into"))
                elif call.skill == "place" and target is not None and not (
                        container(target) or surface(target)):
                    results.append(_fail("preconditions", i, f"{where}: {target.id} is a "
                                         f"{target.cls}; things go on a plate or into a container"))
                elif call.skill == "throw" and target is not None and target.cls != "bin":
                    results.append(_fail("preconditions", i, f"{where}: {target.id} is not a bin"))
                if call.skill != "pour":
                    holding = None
            elif call.skill == "wipe":
                if held is not None and held.cls != "towel":
                    results.append(_fail("preconditions", i, f"{where}: wiping needs the towel "
                                         f"in the gripper, not {held.id}"))
            elif call.skill in ("hand_over", "put_down"):
                holding = None
            elif call.skill == "push":
                o = obj("object")
                near = obj("near")
                if call.arg("direction") is None and call.arg("near") is None:
                    results.append(_fail("preconditions", i, f"{where}: push needs a direction "
                                         "or an object to push it near", Verdict.CLARIFY))
                if o is not None and near is not None and o.id == near.id:
                    results.append(_fail("preconditions", i, f"{where}: cannot push {o.id} "
                                         "near itself"))
        return results or [CheckResult("preconditions", True)]

    return check_preconditions


def make_workspace_check(workspace: Workspace) -> Check:
    def check_workspace(program: ActionProgram, scene: SceneState) -> list[CheckResult]:
        results: list[CheckResult] = []
        for i, call in enumerate(program.steps):
            for _, value in call.args:
                o = scene.get(value) if isinstance(value, str) else None
                if o is not None and not workspace.contains(o.position):
                    r = math.hypot(o.position[0], o.position[1])
                    results.append(_fail("workspace", i, f"step {i + 1} ({call.skill}): {o.id} "
                                         f"is {r * 100:.0f} cm from the robot base, outside the "
                                         f"arm's workspace ({workspace.min_radius_m * 100:.0f}-"
                                         f"{workspace.max_radius_m * 100:.0f} cm)"))
        return results or [CheckResult("workspace", True)]

    return check_workspace
