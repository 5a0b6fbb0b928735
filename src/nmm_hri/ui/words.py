"""Plain words for the page: what the program will do and what the verifier decided."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from nmm_hri.messages import SceneState

_SKILL_WORDS = {
    "home": "go back to the home position",
    "pick": "pick up {object}",
    "place": "put it on {target}",
    "pour": "pour it into {target}",
    "push": "push {object}",
    "wipe": "wipe {area}",
    "throw": "throw it into {bin}",
    "put_down": "put it down",
    "hand_over": "hand it to you",
}


def object_name(object_id: str | None, scene: SceneState | None) -> str:
    """'the red cup' for cup_red (from the scene's class and colour), else the id."""
    if not object_id:
        return "the table"
    obj = scene.get(object_id) if scene is not None else None
    if obj is None:
        return object_id.replace("_", " ")
    colour = "" if obj.colour in ("", "none", "unknown") else obj.colour + " "
    return f"the {colour}{obj.cls}"


def describe_step(step: Mapping[str, Any], scene: SceneState | None) -> str:
    """One program step as a short sentence ("pick up the red cup")."""
    skill = str(step.get("skill", "?"))
    template = _SKILL_WORDS.get(skill, skill.replace("_", " "))
    names = {k: object_name(v if isinstance(v, str) else None, scene)
             for k, v in step.items() if k in ("object", "target", "area", "bin")}
    for key in ("object", "target", "area", "bin"):
        names.setdefault(key, "it")
    text = template.format(**names)
    extra = []
    if skill == "pour" and step.get("angle_deg") is not None:
        extra.append(f"tilted {float(step['angle_deg']):.0f} degrees")
    if skill == "push":
        if step.get("near"):
            extra.append(f"near {object_name(str(step['near']), scene)}")
        elif step.get("direction"):
            extra.append(str(step["direction"]).replace("_", " "))
    if step.get("speed") in ("slow", "fast"):
        extra.append(str(step["speed"]) + "ly")
    return text + (", " + ", ".join(extra) if extra else "")


def verdict_words(verdict: str, reason: str) -> str:
    if verdict == "ok":
        return "Checked: the program is safe to run."
    if verdict == "clarify":
        return f"I need to ask: {reason}"
    return f"I will not do this: {reason}"


# fusion's and the verifier's sentences say how to answer by pointing and speaking; on the
# page a tap (or a button) answers
_POINTING_PHRASES = (
    ("point at it and say 'this'", "tap it on the camera view or press its button"),
    ("Point at it and say 'this'", "Tap it on the camera view"),
    ("or point and say 'this'", "or tap it on the camera view"),
    ("please point at it", "please tap it on the camera view"),
)


def plain(text: str, scene: SceneState | None) -> str:
    """A sentence for the simple view: object ids become names ("cup_red" -> "the red cup"),
    the pointing instructions become tap instructions, the first letter is a capital."""
    out = str(text)
    for old, new in _POINTING_PHRASES:
        out = out.replace(old, new)
    if scene is not None:
        for obj in sorted(scene.objects, key=lambda o: -len(o.id)):
            # "cup_red" is an id; "plate" is a word as well ("the white plate" stays)
            if obj.id in out and not obj.id.isalpha():
                name = object_name(obj.id, scene)
                out = re.sub(rf"(?:\bthe )?\b{re.escape(obj.id)}\b", name, out)
    out = re.sub(r"\s+", " ", out).strip()
    return out[:1].upper() + out[1:]


def short_name(object_id: str, scene: SceneState | None) -> str:
    """'red cup' (the name without 'the'), for lists and buttons."""
    name = object_name(object_id, scene)
    return name[4:] if name.startswith("the ") else name


def sentence(steps: list[str]) -> str:
    """'I will pick up the red cup and put it on the plate.'"""
    if not steps:
        return ""
    return f"I will {and_list(steps)}."


def and_list(items: list[str], word: str = "and") -> str:
    if len(items) == 1:
        return items[0]
    return ", ".join(items[:-1]) + f" {word} " + items[-1]
