"""The robot skill API: the only calls a program may contain.

This table is the single source for the verifier's type and bound checks, the LLM
prompt's API section and JSON schema, and the executor's dispatch, so they cannot drift.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ArgKind = Literal["object", "float", "int", "enum"]

# Hard limits that no program may exceed (the verifier enforces them in code).
MAX_TOOL_SPEED_M_S = 0.25  # collaborative speed near a person
MIN_TOOL_SPEED_M_S = 0.01
GRIPPER_MAX_OPENING_M = 0.085  # two-finger gripper stroke (Robotiq 2F-85 class)
DIRECTIONS = ("left", "right", "away", "toward_user")


@dataclass(frozen=True)
class ArgSpec:
    name: str
    kind: ArgKind
    required: bool = True
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class SkillSpec:
    name: str
    doc: str
    args: tuple[ArgSpec, ...]
    needs_held: bool | None  # True: must hold something; False: must be free; None: either

    def arg(self, name: str) -> ArgSpec | None:
        return next((a for a in self.args if a.name == name), None)


_SPEED = ArgSpec(
    "speed", "float", required=False, minimum=MIN_TOOL_SPEED_M_S, maximum=MAX_TOOL_SPEED_M_S,
    unit="m/s", doc="tool speed",
)

SKILLS: dict[str, SkillSpec] = {
    s.name: s
    for s in (
        SkillSpec("home", "Move to the home pose.", (_SPEED,), needs_held=None),
        SkillSpec(
            "pick",
            "Open the gripper to the object's width, approach from above its height, grasp, lift.",
            (ArgSpec("object", "object", doc="id of the object to grasp"), _SPEED),
            needs_held=False,
        ),
        SkillSpec(
            "place",
            "Put the held object on or into the target object.",
            (ArgSpec("target", "object", doc="id of a container or surface"), _SPEED),
            needs_held=True,
        ),
        SkillSpec(
            "put_down",
            "Set the held object back down where it was picked.",
            (_SPEED,),
            needs_held=True,
        ),
        SkillSpec(
            "pour",
            "Hold the held container above the target, tilt to angle_deg, hold, return upright.",
            (
                ArgSpec("target", "object", doc="id of the container poured into"),
                ArgSpec("angle_deg", "float", minimum=0.0, maximum=180.0, unit="degrees"),
                ArgSpec("hold_s", "float", required=False, minimum=0.0, maximum=10.0, unit="s"),
                _SPEED,
            ),
            needs_held=True,
        ),
        SkillSpec(
            "push",
            "Push the object along the table in a direction, or near another object or the user.",
            (
                ArgSpec("object", "object", doc="id of the object pushed"),
                ArgSpec("direction", "enum", required=False, choices=DIRECTIONS),
                ArgSpec("near", "object", required=False, doc="id of an object to push towards"),
                ArgSpec("distance_m", "float", required=False, minimum=0.01, maximum=0.30,
                        unit="m"),
                _SPEED,
            ),
            needs_held=False,
        ),
        SkillSpec(
            "wipe",
            "Wipe back and forth with the held towel over the area (an object, or the table).",
            (
                ArgSpec("area", "object", required=False, doc="id of the area; table if absent"),
                ArgSpec("passes", "int", required=False, minimum=1, maximum=6),
                _SPEED,
            ),
            needs_held=True,
        ),
        SkillSpec(
            "throw",
            "Carry the held object over the bin and release it.",
            (ArgSpec("bin", "object", doc="id of the bin"), _SPEED),
            needs_held=True,
        ),
        SkillSpec(
            "hand_over",
            "Bring the held object to the user's side of the table and set it down.",
            (_SPEED,),
            needs_held=True,
        ),
    )
}
