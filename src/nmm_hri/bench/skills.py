"""Skill benchmark: every skill on seeded random layouts, success judged from physics.

run_skill_bench(trials=20, seed=0) returns
{"skills": {"<skill>": {"success_rate": r, "trials": n}, ...},
 "pour_transfer_ratio_90deg": mean share of the water moved at 90 degrees,
 "sim_realtime_factor": simulated seconds per wall second, "render_fps": RGB-D frames/s};
with details=True also per-skill "failures",
 "unplanned_contacts" (arm-object contacts outside any step's targets) and "wall_s".

Each trial builds a random layout from its own seed, picks the skill's arguments at random
(seeded), verifies the program with the simulator checks (a layout where the request is
impossible gets new arguments, up to a few tries: that is not a skill failure), executes
it, and judges the outcome from the simulation.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from nmm_hri.messages import ActionProgram, ExecutionStatus, SkillCall
from nmm_hri.progress import Bar

SKILL_NAMES = ("home", "pick", "place", "put_down", "pour", "push", "wipe", "throw",
               "hand_over")
GRASPABLE = ("cup_red", "cup_blue", "bottle", "rubbish", "towel")


def _call(skill: str, **args: Any) -> SkillCall:
    return SkillCall(skill, tuple(args.items()))


@dataclass
class TrialResult:
    skill: str
    seed: int
    ok: bool
    reason: str
    sim_s: float
    wall_s: float
    unplanned: int
    pour_ratio: float | None = None


def _candidates(skill: str, rng: np.random.Generator) -> list[tuple[list[SkillCall],
                                                                    dict[str, Any]]]:
    """Programs to try (in a seeded random order) and what to judge."""
    out: list[tuple[list[SkillCall], dict[str, Any]]] = []
    if skill == "home":
        for o in rng.permutation(GRASPABLE):
            out.append(([_call("pick", object=str(o)), _call("home")], {}))
    elif skill == "pick":
        for o in rng.permutation(GRASPABLE):
            out.append(([_call("pick", object=str(o))], {"object": str(o)}))
    elif skill == "place":
        for cup in rng.permutation(["cup_red", "cup_blue"]):
            for tgt in rng.permutation(["plate", "bowl_green", "bowl_yellow"]):
                out.append(([_call("pick", object=str(cup)), _call("place", target=str(tgt))],
                            {"object": str(cup), "target": str(tgt)}))
    elif skill == "put_down":
        for o in rng.permutation(GRASPABLE):
            out.append(([_call("pick", object=str(o)), _call("put_down")], {"object": str(o)}))
    elif skill == "pour":
        for cup in rng.permutation(["cup_red", "cup_blue"]):
            for tgt in rng.permutation(["bowl_green", "bowl_yellow"]):
                out.append(([_call("pick", object=str(cup)),
                             _call("pour", target=str(tgt), angle_deg=90.0),
                             _call("put_down")], {"source": str(cup), "target": str(tgt)}))
    elif skill == "push":
        objs = list(rng.permutation(["plate", "cup_red", "cup_blue", "bowl_green"]))
        dirs = list(rng.permutation(["left", "right", "away", "toward_user"]))
        for o in objs:
            for dname in dirs:
                out.append(([_call("push", object=str(o), direction=str(dname),
                                   distance_m=0.08)], {"object": str(o),
                                                       "direction": str(dname)}))
            for near in rng.permutation(["bowl_green", "bowl_yellow", "plate"]):
                if near != o:
                    out.append(([_call("push", object=str(o), near=str(near))],
                                {"object": str(o), "near": str(near)}))
        order = rng.permutation(len(out))
        out = [out[i] for i in order]
    elif skill == "wipe":
        out.append(([_call("pick", object="towel"), _call("wipe", passes=3),
                     _call("put_down")], {"passes": 3}))
        out.append(([_call("pick", object="towel"), _call("wipe", area="plate", passes=3),
                     _call("put_down")], {"passes": 3}))
    elif skill == "throw":
        out.append(([_call("pick", object="rubbish"), _call("throw", bin="bin")],
                    {"object": "rubbish"}))
    elif skill == "hand_over":
        for o in rng.permutation(["cup_red", "cup_blue", "bottle", "rubbish"]):
            out.append(([_call("pick", object=str(o)), _call("hand_over")], {"object": str(o)}))
    return out


def run_trial(skill: str, seed: int, max_candidates: int = 8) -> TrialResult:
    """One seeded trial of one skill."""
    from nmm_hri.execute.executor import Executor
    from nmm_hri.motion.skills import DIRECTION_VECTORS
    from nmm_hri.sim import outcomes as oc
    from nmm_hri.sim.checks import sim_checks
    from nmm_hri.sim.robot import SimRobot
    from nmm_hri.sim.world import SimWorld
    from nmm_hri.verify import Verifier

    t_wall = time.perf_counter()
    world = SimWorld("random", seed)
    sim0 = world.time
    verifier = Verifier(extra_checks=sim_checks(world))
    rng = np.random.default_rng(seed * 7919 + SKILL_NAMES.index(skill))
    scene = world.scene_state()
    chosen = None
    reasons = []
    for steps, info in _candidates(skill, rng)[:max_candidates]:
        report, verified = verifier.verify(ActionProgram(tuple(steps), source="bench"), scene)
        if verified is not None:
            chosen = (steps, info, verified)
            break
        reasons.append(report.reason)
    if chosen is None:
        return TrialResult(skill, seed, False, "no feasible request in this layout: "
                           + "; ".join(reasons[:2]), world.time - sim0,
                           time.perf_counter() - t_wall, 0)
    steps, info, verified = chosen
    robot = SimRobot(world)
    executor = Executor(robot, world)
    n_water = 0
    if skill == "pour":
        n_water = oc.water_inside(world, info["source"], info["source"])
    start_xy = None
    if skill == "push":
        start_xy = np.array(scene.get(info["object"]).position[:2])  # type: ignore[union-attr]
    trace = None
    if skill == "wipe":
        trace = oc.TraceRecorder("towel")
        world.add_step_hook(trace)
    pour_ratio: float | None = None
    judged: oc.Outcome | None = None
    result = executor.run(verified, scene)
    if result.status is not ExecutionStatus.SUCCEEDED:
        judged = oc.Outcome(False, result.message)
    else:
        world.advance(0.5)
        if skill == "home":
            judged = oc.judge_home(world)
        elif skill == "pick":
            judged = oc.judge_pick(world, info["object"])
        elif skill == "place":
            judged = oc.judge_on(world, info["object"], info["target"])
        elif skill == "put_down":
            o = scene.get(info["object"])
            assert o is not None
            judged = oc.judge_at(world, info["object"], o.position)
        elif skill == "pour":
            judged = oc.judge_pour(world, info["source"], info["target"], n_water)
            pour_ratio = judged.value
        elif skill == "push":
            assert start_xy is not None
            if "near" in info:
                judged = oc.judge_near(world, info["object"], info["near"])
            else:
                judged = oc.judge_push(world, info["object"], start_xy,
                                       DIRECTION_VECTORS[info["direction"]], 0.08)
        elif skill == "wipe":
            plan = next(p for p in executor.plans if p.call.skill == "wipe")
            e: dict[str, Any] = dict(plan.expect)
            assert trace is not None
            judged = oc.judge_wipe(trace.points, e["centre"], float(e["amplitude_m"]),
                                   int(e["passes"]), float(e["surface_z"]))
        elif skill == "throw":
            judged = oc.judge_in(world, info["object"], "bin")
        elif skill == "hand_over":
            judged = oc.judge_hand_over(world, info["object"])
    assert judged is not None
    unplanned = len({(round(t, 1), g, o) for t, g, o in robot.unplanned_contacts})
    world.close()
    return TrialResult(skill, seed, judged.ok, judged.reason, world.time - sim0,
                       time.perf_counter() - t_wall, unplanned, pour_ratio)


def _run(args: tuple[str, int]) -> TrialResult:
    return run_trial(*args)


def measure_render_fps(frames: int = 20) -> float:
    from nmm_hri.sim.world import SimWorld

    with SimWorld("default") as world:
        world.render_rgbd()
        t = time.perf_counter()
        for _ in range(frames):
            world.render_rgbd()
        return frames / (time.perf_counter() - t)


def run_skill_bench(trials: int = 20, seed: int = 0, *, workers: int | None = None,
                    skills: tuple[str, ...] = SKILL_NAMES, details: bool = False
                    ) -> dict[str, Any]:
    """Run every skill on `trials` seeded random layouts; see the module docstring.
    details=True adds per-skill "failures", "unplanned_contacts" and "wall_s"."""
    jobs = [(s, seed + k) for s in skills for k in range(trials)]
    n_workers = workers if workers is not None else max(1, min(2, os.cpu_count() or 1))
    t0 = time.perf_counter()
    if n_workers > 1:
        with ProcessPoolExecutor(n_workers) as pool:
            results = list(Bar(pool.map(_run, jobs), desc="bench skills", total=len(jobs),
                               unit="trial"))
    else:
        results = [_run(j) for j in Bar(jobs, desc="bench skills", unit="trial")]
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {"skills": {}}
    for s in skills:
        rs = [r for r in results if r.skill == s]
        out["skills"][s] = {
            "success_rate": sum(r.ok for r in rs) / len(rs) if rs else 0.0,
            "trials": len(rs),
            "failures": [f"seed {r.seed}: {r.reason}" for r in rs if not r.ok],
        }
    ratios = [r.pour_ratio for r in results if r.pour_ratio is not None]
    out["pour_transfer_ratio_90deg"] = float(np.mean(ratios)) if ratios else 0.0
    sim_total = sum(r.sim_s for r in results)
    wall_total = sum(r.wall_s for r in results)
    out["sim_realtime_factor"] = sim_total / wall_total if wall_total > 0 else 0.0
    out["render_fps"] = measure_render_fps()
    if details:
        out["unplanned_contacts"] = sum(r.unplanned for r in results)
        out["wall_s"] = wall
    else:
        for v in out["skills"].values():
            v.pop("failures")
    return out
