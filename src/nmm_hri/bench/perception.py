"""Perception benchmark on the simulated scene: objects, skeleton ray, selection, low light.

Everything is seeded. One trial: the simulated user points at a random cup of the
paper's six-cup layout; frames rendered during the hold go through `Perception`; the
rays choose a cup (fusion's Eq. 1 resolver) among the *perceived* cups. Objects are
scored on seeded random layouts of the standard objects against the simulator's truth.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.messages import PointingRay, SceneObject
from nmm_hri.perception.geometry import angle_between_deg
from nmm_hri.perception.lowlight import LUX_LEVELS, simulate_low_light
from nmm_hri.perception.pipeline import Perception, PerceptionConfig

os.environ.setdefault("MUJOCO_GL", "egl")


def _visible_objects(world: Any, min_pixels: int = 150) -> set[str]:
    """Objects the camera sees whole enough to be measured: enough pixels, not cut by the
    image border (from a segmentation render)."""
    import mujoco

    cam = world.spec.camera
    r = mujoco.Renderer(world.model, cam.height, cam.width)
    try:
        r.enable_segmentation_rendering()
        r.update_scene(world.data, camera="rgbd")
        seg = r.render()[..., 0]
    finally:
        r.close()
    body = np.where(seg >= 0, world.model.geom_bodyid[np.clip(seg, 0, None)], -1)
    out: set[str] = set()
    for oid, b in world.object_body.items():
        mask = body == b
        n = int(mask.sum())
        border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
        if n >= min_pixels and not border:
            out.add(oid)
    return out


def _match(perceived: tuple[SceneObject, ...], truth: SceneObject, gate_m: float = 0.05
           ) -> SceneObject | None:
    best = min(perceived, default=None,
               key=lambda o: np.hypot(o.position[0] - truth.position[0],
                                      o.position[1] - truth.position[1]))
    if best is None or np.hypot(best.position[0] - truth.position[0],
                                best.position[1] - truth.position[1]) > gate_m:
        return None
    return best


def bench_objects(layouts: int = 10, seed: int = 0) -> dict[str, Any]:
    from nmm_hri.sim.world import SimWorld

    pos_err: list[float] = []
    size_err: list[float] = []
    found = total = correct = 0
    colour_ok = 0
    per_class: dict[str, list[int]] = {}
    ms: list[float] = []
    for k in range(layouts):
        with SimWorld("random", seed + k) as world:
            frame = world.render_rgbd(noise=True)
            visible = _visible_objects(world)
            perception = Perception(PerceptionConfig(people=False))
            t0 = time.perf_counter()
            result = perception.process(frame)
            ms.append((time.perf_counter() - t0) * 1e3)
            for truth in world.scene_state().objects:
                if truth.id not in visible or truth.width_m < 0.03:
                    continue
                total += 1
                m = _match(result.objects, truth)
                stats = per_class.setdefault(truth.cls, [0, 0])
                stats[1] += 1
                if m is None:
                    continue
                found += 1
                pos_err.append(float(np.linalg.norm(np.subtract(m.position, truth.position))))
                size_err.append(abs(m.height_m - truth.height_m))
                size_err.append(abs(m.width_m - truth.width_m))
                correct += m.cls == truth.cls
                stats[0] += m.cls == truth.cls
                colour_ok += m.colour == truth.colour
    return {
        "object_layouts": layouts,
        "objects_scored": total,
        "object_recall": found / max(total, 1),
        "object_position_error_m_median": float(np.median(pos_err)) if pos_err else None,
        "object_position_error_m_p90": float(np.percentile(pos_err, 90)) if pos_err else None,
        "object_size_error_m_median": float(np.median(size_err)) if size_err else None,
        "classification_accuracy": correct / max(found, 1),
        "colour_accuracy": colour_ok / max(found, 1),
        "classification_accuracy_per_class": {c: s[0] / max(s[1], 1)
                                              for c, s in sorted(per_class.items())},
        "objects_ms_median": float(np.median(ms)) if ms else None,
    }


def bench_pointing(trials: int = 200, seed: int = 0, frames_per_trial: int = 4,
                   lux: float | None = None) -> dict[str, Any]:
    """Clutter trials: the pointed cup among six, optionally at an illuminance (lux)."""
    from nmm_hri.sim.world import SimWorld

    rng = np.random.default_rng(seed)
    angle_err: list[float] = []
    correct = 0
    statuses: dict[str, int] = {}
    stage: dict[str, list[float]] = {"objects_ms": [], "pose_ms": [], "lift_ms": [],
                                     "total_ms": []}
    with SimWorld("six_cups", seed) as world, Perception(seed=seed) as perception:
        cups = world.scene_state().objects
        for _ in range(trials):
            target = cups[int(rng.integers(len(cups)))]
            world.human.clear()
            t0 = world.time
            world.human.point_at(target.position, t0 + 0.05, 1.2, offset_m=(0, 0, 0),
                                 noise_m=0.0)
            world.advance(0.05 + 0.6 + 0.3)  # into the hold
            rays: list[PointingRay] = []
            objects: tuple[SceneObject, ...] = ()
            perception.lifter.reset()
            for _ in range(frames_per_trial):
                frame = world.render_rgbd(noise=True)
                if lux is not None:
                    frame = simulate_low_light(frame, lux, rng)
                res = perception.process(frame)
                statuses[res.person_status.value] = statuses.get(res.person_status.value, 0) + 1
                for key in ("objects_ms", "pose_ms", "lift_ms"):
                    stage[key].append(getattr(res.timings, key))
                stage["total_ms"].append(res.timings.total_ms)
                objects = res.objects
                if res.ray is not None:
                    rays.append(res.ray)
                    truth = world.pointing_ray()
                    angle_err.append(angle_between_deg(res.ray.direction, truth.direction))
                world.advance(1.0 / 15.0)
            perceived_cups = [o for o in objects if o.cls == "cup"] or list(objects)
            choice = resolve_deictic(rays, perceived_cups, max_distance_m=0.2,
                                     min_separation=0.5)
            chosen = next((o for o in perceived_cups if o.id == choice.object_id), None)
            if chosen is not None:
                nearest = min(cups, key=lambda c: float(np.linalg.norm(
                    np.subtract(c.position, chosen.position))))
                correct += nearest.id == target.id
            world.advance(1.0)  # lower the arm
    return {
        "trials": trials,
        "selection_accuracy": correct / max(trials, 1),
        "ray_angle_error_deg_median": float(np.median(angle_err)) if angle_err else None,
        "ray_angle_error_deg_p90": float(np.percentile(angle_err, 90)) if angle_err else None,
        "person_status_counts": statuses,
        "stage_ms_median": {k: float(np.median(v)) if v else None for k, v in stage.items()},
    }


def run_perception_bench(trials: int = 200, seed: int = 0, *, object_layouts: int = 20,
                         lux_levels: tuple[float, ...] = tuple(float(x) for x in LUX_LEVELS),
                         lux_trials: int = 20, frames_per_trial: int = 4) -> dict[str, Any]:
    """Everything issue 4 asks for, as one JSON-able dict (640x480, this machine)."""
    t0 = time.perf_counter()
    objects = bench_objects(object_layouts, seed)
    pointing = bench_pointing(trials, seed, frames_per_trial)
    low: dict[str, float] = {}
    for lux in lux_levels:
        low[f"{lux:g}"] = bench_pointing(lux_trials, seed + 7, frames_per_trial,
                                         lux=lux)["selection_accuracy"]
    stage = pointing["stage_ms_median"]
    return {
        **objects,
        "clutter_trials": pointing["trials"],
        "selection_accuracy_clutter": pointing["selection_accuracy"],
        "ray_angle_error_deg_median": pointing["ray_angle_error_deg_median"],
        "ray_angle_error_deg_p90": pointing["ray_angle_error_deg_p90"],
        "person_status_counts": pointing["person_status_counts"],
        "ms_per_frame_median": stage["total_ms"],
        "ms_per_stage_median": {k: v for k, v in stage.items() if k != "total_ms"},
        "low_light_trials_per_level": lux_trials,
        "low_light_selection_accuracy": low,
        "bench_wall_s": time.perf_counter() - t0,
    }
