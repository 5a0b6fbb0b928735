"""Plain words for the page: what the program will do and what the verifier decided."""

from __future__ import annotations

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
