"""JSON schemas for the model's answer, built per request from the API and the scene.

Only known actions/skills, only object ids present in the scene, only argument values in
the API's bounds. The same schema becomes a llama.cpp grammar (local backend) or an OpenAI
``response_format`` (openai backend), and :mod:`.parse` re-checks every reply against it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from nmm_hri.api import SKILLS, ArgSpec, SkillSpec
from nmm_hri.messages import SceneState
from nmm_hri.vocabulary import Vocabulary

MAX_STEPS = 8


def _object_ids(scene: SceneState) -> list[str]:
    return sorted(scene.ids)


def intention_schema(scene: SceneState, vocab: Vocabulary, max_steps: int = MAX_STEPS
                     ) -> dict[str, Any]:
    """{"steps": [{"action": <action name>, "object": <scene id> | null}, ...]}."""
    ids: list[Any] = [*_object_ids(scene), None]
    return {
        "type": "object",
        "properties": {
            "steps": {
                "type": "array",
                "maxItems": max_steps,
                "items": {
                    "type": "object",
                    "properties": {
                        "action": {"type": "string", "enum": sorted(vocab.actions)},
                        "object": {"enum": ids},
                    },
                    "required": ["action", "object"],
                    "additionalProperties": False,
                },
            }
        },
        "required": ["steps"],
        "additionalProperties": False,
    }


def choice_schema(n_options: int) -> dict[str, Any]:
    """{"choice": <index of one of the offered options>}."""
    return {
        "type": "object",
        "properties": {"choice": {"type": "integer", "enum": list(range(n_options))}},
        "required": ["choice"],
        "additionalProperties": False,
    }


def _arg_schema(arg: ArgSpec, scene: SceneState) -> dict[str, Any]:
    if arg.kind == "object":
        return {"type": "string", "enum": _object_ids(scene)}
    if arg.kind == "enum":
        return {"type": "string", "enum": list(arg.choices)}
    out: dict[str, Any] = {"type": "integer" if arg.kind == "int" else "number"}
    if arg.minimum is not None:
        out["minimum"] = arg.minimum
    if arg.maximum is not None:
        out["maximum"] = arg.maximum
    return out


def skill_call_schema(spec: SkillSpec, scene: SceneState) -> dict[str, Any]:
    props: dict[str, Any] = {"skill": {"type": "string", "enum": [spec.name]}}
    for arg in spec.args:
        props[arg.name] = _arg_schema(arg, scene)
    return {
        "type": "object",
        "properties": props,
        "required": ["skill", *(a.name for a in spec.args if a.required)],
        "additionalProperties": False,
    }


def program_schema(scene: SceneState, skills: Mapping[str, SkillSpec] = SKILLS,
                   max_steps: int = MAX_STEPS) -> dict[str, Any]:
    """{"program": [<skill call>, ...]}: each call one of the API's skills, typed, bounded."""
    return {
        "type": "object",
        "properties": {
            "program": {
                "type": "array",
                "maxItems": max_steps,
                "items": {"anyOf": [skill_call_schema(s, scene) for s in skills.values()]},
            }
        },
        "required": ["program"],
        "additionalProperties": False,
    }
