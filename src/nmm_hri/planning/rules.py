"""The rule compiler: intention -> action program, from the action definitions data file.

It tracks what the gripper holds while it compiles (state feedback): a pick of the object
already held is skipped, a pick while holding something else first puts that down, an
action that needs something held when nothing is fails with a reason.
"""

from __future__ import annotations

from typing import Any

from nmm_hri.errors import NmmHriError
from nmm_hri.messages import ActionProgram, Intention, IntentStep, ParamValue, SceneState, SkillCall
from nmm_hri.vocabulary import ActionDefinition, Vocabulary, default_vocabulary

_RELEASES = {"place", "throw", "hand_over", "put_down"}


class CompileError(NmmHriError):
    """The intention cannot become a program; the message says why, in plain words."""


def _speed(value: ParamValue, vocab: Vocabulary) -> ParamValue:
    if isinstance(value, str):
        return vocab.speeds_m_s.get(value, value)  # an unknown word stays: the verifier rejects
    return value


def _fill(template: Any, step: IntentStep, action: ActionDefinition, scene: SceneState,
          vocab: Vocabulary) -> ParamValue:
    if not (isinstance(template, str) and template.startswith("$")):
        return template  # type: ignore[no-any-return]
    name = template[1:]
    if name == "object":
        return step.object_id
    if name.startswith("scene."):
        cls = name.removeprefix("scene.")
        found = scene.first_of_class(cls)
        if found is None:
            raise CompileError(f"to {step.action} I need a {cls}, and I see none on the table")
        return found.id
    value = step.param(name, action.defaults.get(name))
    if name == "speed":
        return _speed(value if value is not None else "normal", vocab)
    return value


def compile_intention(
    intention: Intention, scene: SceneState, vocabulary: Vocabulary | None = None
) -> ActionProgram:
    vocab = vocabulary or default_vocabulary()
    holding = scene.holding
    calls: list[SkillCall] = []

    def held_class() -> str | None:
        obj = scene.get(holding) if holding else None
        return obj.cls if obj else None

    for step in intention.steps:
        action = vocab.actions.get(step.action)
        if action is None:
            known = ", ".join(sorted(vocab.actions))
            raise CompileError(f"I don't know how to {step.action!r}; I know: {known}")
        if action.needs_held and holding is None and not _first_step_picks(action):
            raise CompileError(
                f"to {step.action} I must be holding something: first say 'pick this ...'"
            )
        for template in action.steps:
            skill = template["skill"]
            unless = template.get("unless_holding")
            if unless is not None and held_class() == unless:
                continue
            args = {
                key: _fill(value, step, action, scene, vocab)
                for key, value in template.items()
                if key not in ("skill", "unless_holding")
            }
            if skill == "pick":
                target = args.get("object")
                if target is not None and target == holding:
                    continue  # already held: state feedback skips the pick
                if holding is not None:
                    calls.append(SkillCall("put_down", (("speed", args.get("speed")),)))
                    holding = None
            if skill in _RELEASES and holding is None:
                raise CompileError(f"to {step.action} I must be holding something")
            calls.append(SkillCall(skill, tuple((k, v) for k, v in args.items() if v is not None)))
            if skill == "pick":
                holding = str(args.get("object"))
            elif skill in _RELEASES:
                holding = None
    return ActionProgram(steps=tuple(calls), source="rules")


def _first_step_picks(action: ActionDefinition) -> bool:
    return bool(action.steps) and action.steps[0].get("skill") == "pick"
