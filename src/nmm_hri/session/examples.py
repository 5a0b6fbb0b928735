"""The paper's scenarios and the bad-input cases, as scripts, and their example sessions.

A script is a list of (spoken fragment, object id pointed at while saying it, or None).
The demo runs the same scenarios in the simulated scene.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nmm_hri.messages import SceneState
from nmm_hri.session.synth import Person, default_scene, scripted_session


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str  # simple | causal | sequential | household | bad-input
    script: tuple[tuple[str, str | None], ...]
    expect_verdict: str = "ok"
    expect_skills: tuple[str, ...] = ()  # the program's skills, in order
    expect_objects: tuple[str | None, ...] = ()  # each sub-command's chosen object
    holding: str | None = None
    description: str = ""
    no_rays: bool = False  # the person does not point at all
    expect_reason: str = ""  # a phrase the reason must contain
    extra: dict[str, Any] = field(default_factory=dict)


PAPER_SCENARIOS: tuple[Scenario, ...] = (
    Scenario("home", "simple", (("home", None),), expect_skills=("home",),
             expect_objects=(None,), description="(home)"),
    Scenario("throw", "simple", (("throw it away", None),), holding="rubbish",
             expect_skills=("throw",), expect_objects=(None,),
             description="(throw) while holding the rubbish"),
    Scenario("pick_cup", "simple", (("pick this cup", "cup_red"), ("finish", None)),
             expect_skills=("pick",), expect_objects=("cup_red",), description="(pick, cup)"),
    Scenario("push_plate_near", "simple", (("push this plate", "plate"), ("near", None)),
             expect_skills=("push",), expect_objects=("plate",),
             description="(push, plate, near): towards the user"),
    Scenario("pick_cup_put_bowl", "causal",
             (("pick this cup", "cup_blue"), ("and put it in that bowl", "bowl_yellow"),
              ("finish", None)),
             expect_skills=("pick", "place"), expect_objects=("cup_blue", "bowl_yellow"),
             description="(pick, cup, put, bowl)"),
    Scenario("pick_cup_pour_cup", "causal",
             (("pick this cup", "cup_red"), ("pour it into that cup", "cup_blue"),
              ("finish", None)),
             expect_skills=("pick", "pour"), expect_objects=("cup_red", "cup_blue"),
             description="(pick, cup, pour, cup)"),
    Scenario("pick_cup_pour_bowl_90", "causal",
             (("pick this cup", "cup_red"), ("and pour it into that bowl", "bowl_green"),
              ("ninety degrees", None), ("finish", None)),
             expect_skills=("pick", "pour"), expect_objects=("cup_red", "bowl_green"),
             description="(pick, cup, pour, bowl, angle = 90 degrees)"),
    Scenario("pick_and_throw_rubbish", "sequential",
             (("pick this rubbish", "rubbish"), ("and throw it", None), ("finish", None)),
             expect_skills=("pick", "throw"), expect_objects=("rubbish", None),
             description="household: pick and throw the rubbish"),
    Scenario("add_water_and_pass", "sequential",
             (("pick this bottle", "bottle"), ("pour into that cup", "cup_blue"),
              ("then pick that cup", "cup_blue"), ("and pass it to me", None),
              ("finish", None)),
             expect_skills=("pick", "pour", "put_down", "pick", "hand_over"),
             expect_objects=("bottle", "cup_blue", "cup_blue", None),
             description="household: add water to the cup and pass it"),
    Scenario("pour_muesli_add_milk", "sequential",
             (("pick this cup", "cup_red"), ("pour it into that bowl", "bowl_green"),
              ("pick this bottle", "bottle"), ("pour into that bowl", "bowl_green"),
              ("finish", None)),
             expect_skills=("pick", "pour", "put_down", "pick", "pour"),
             expect_objects=("cup_red", "bowl_green", "bottle", "bowl_green"),
             description="household: pour the muesli (red cup), then add milk (bottle)"),
    Scenario("clean_table_with_towel", "sequential",
             (("clean the table with the towel", None), ("finish", None)),
             expect_skills=("pick", "wipe"), expect_objects=(None,),
             description="household: clean the table (the towel is fetched first)"),
)

BAD_INPUT: tuple[Scenario, ...] = (
    Scenario("bad_no_pointing", "bad-input", (("pick this cup", None), ("finish", None)),
             expect_verdict="clarify", no_rays=True, expect_reason="did not see you point",
             description="a pronoun with no ray in its window"),
    Scenario("bad_points_at_nothing", "bad-input",
             (("pick this cup", "__nowhere__"), ("finish", None)), expect_verdict="clarify",
             expect_reason="pointed at nothing", description="the ray points at nothing"),
    Scenario("bad_class_not_in_scene", "bad-input",
             (("pick this box", "cup_red"), ("finish", None)), expect_verdict="clarify",
             expect_reason="no box", description="a class not in the scene"),
    Scenario("bad_unknown_action", "bad-input", (("dance with that cup", "cup_red"),),
             expect_verdict="clarify", expect_reason="did not hear an action",
             description="an action the definitions do not know"),
    Scenario("bad_angle_out_of_range", "bad-input",
             (("pick this cup", "cup_red"), ("pour it into that bowl", "bowl_green"),
              ("two hundred and seventy degrees", None), ("finish", None)),
             expect_verdict="rejected", expect_reason="between 0 and 180",
             description="a metric out of range"),
    Scenario("bad_missing_object", "bad-input", (("pick", None), ("finish", None)),
             expect_verdict="clarify", expect_reason="pick what",
             description="a sub-command without its object"),
    Scenario("bad_ambiguous_cup", "bad-input", (("pick the cup", None), ("finish", None)),
             expect_verdict="clarify", expect_reason="which cup",
             description="two cups and no pointing: ask which"),
    Scenario("bad_cancel", "bad-input", (("pick this cup", "cup_red"), ("cancel", None)),
             expect_verdict="rejected", expect_reason="cancelled",
             description="the user cancels"),
    Scenario("bad_pour_nothing_held", "bad-input",
             (("pour it into that bowl", "bowl_green"), ("finish", None)),
             expect_verdict="rejected", expect_reason="holding",
             description="pour with nothing in the gripper"),
    Scenario("bad_garbled", "bad-input", (("uh the um flibber", None),),
             expect_verdict="clarify", expect_reason="did not hear an action",
             description="a garbled utterance"),
    Scenario("bad_pick_bowl_too_wide", "bad-input",
             (("pick this bowl", "bowl_green"), ("finish", None)), expect_verdict="rejected",
             expect_reason="wide", description="an object wider than the gripper opens"),
)


def scenario_session(scenario: Scenario, scene: SceneState | None = None, *, seed: int = 0,
                     person: Person | None = None, word_jitter_s: float = 0.0
                     ) -> dict[str, Any]:
    """The session dict for a scenario in a scene (default: the example tabletop)."""
    scene = scene or default_scene(scenario.holding)
    if scenario.holding is not None and scene.holding != scenario.holding:
        scene = SceneState(scene.objects, scenario.holding)
    script = list(scenario.script)
    extra_objects = []
    if any(t == "__nowhere__" for _, t in script):
        # a point on the floor far from every object, to aim at
        from nmm_hri.messages import SceneObject

        ghost = SceneObject("__nowhere__", "none", "", (0.7, 0.9, -0.6), 0.01, 0.01)
        extra_objects.append(ghost)
        scene_for_rays = SceneState((*scene.objects, ghost), scene.holding)
    else:
        scene_for_rays = scene
    data = scripted_session(
        scene_for_rays, script, person=person, rng=np.random.default_rng(seed),
        word_jitter_s=word_jitter_s, description=f"{scenario.name}: {scenario.description}",
        expect={
            "verdict": scenario.expect_verdict,
            "program": [{"skill": s} for s in scenario.expect_skills] or None,
            "objects": list(scenario.expect_objects) or None,
        },
    )
    if extra_objects:
        data["scene"] = [o for o in data["scene"] if o["id"] != "__nowhere__"]
    if scenario.no_rays:
        data["rays"] = []
    return data


def write_examples(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    (out / "bad").mkdir(exist_ok=True)
    paths = []
    for scenario in PAPER_SCENARIOS + BAD_INPUT:
        folder = out / "bad" if scenario.kind == "bad-input" else out
        path = folder / f"{scenario.name}.json"
        session = scenario_session(scenario, person=Person(noise_deg=2.0))
        path.write_text(json.dumps(session, indent=1) + "\n")
        paths.append(path)
    return paths
