"""Perception benchmark on the simulated scene: objects, skeleton ray, selection, low light.

Everything is seeded. One trial: the simulated user points at a random cup of the
paper's six-cup layout; frames rendered during the hold go through `Perception`; the
rays choose a cup (fusion's Eq. 1 resolver) among the *perceived* cups. Objects are
scored on seeded random layouts of the standard objects against the simulator's truth.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.messages import PointingRay, SceneObject
from nmm_hri.perception.geometry import angle_between_deg
from nmm_hri.perception.lowlight import LUX_LEVELS, simulate_low_light
from nmm_hri.perception.pipeline import Perception, PerceptionConfig
from nmm_hri.perception.self_filter import robot_mask_from_segmentation
from nmm_hri.progress import Bar
from nmm_hri.sim.gl_backend import configure_gl_backend

configure_gl_backend()  # EGL, else OSMesa, when headless and MUJOCO_GL unset


def _segmentation(world: Any, hide_robot: bool) -> np.ndarray[Any, Any]:
    """(H, W) body id per pixel of the RGB-D camera (-1: none); hide_robot: as if the
    arm were not there (its geoms moved out of view)."""
    import mujoco

    from nmm_hri.perception.self_filter import _robot_body_ids

    cam = world.spec.camera
    m = world.model
    r = mujoco.Renderer(m, cam.height, cam.width)
    try:
        r.enable_segmentation_rendering()
        r.update_scene(world.data, camera="rgbd")
        if hide_robot:
            robot = set(_robot_body_ids(m, None).tolist())
            for i in range(r.scene.ngeom):
                g = r.scene.geoms[i]
                if g.objtype == int(mujoco.mjtObj.mjOBJ_GEOM) \
                        and int(m.geom_bodyid[g.objid]) in robot:
                    g.pos[:] = (0.0, 0.0, -50.0)
        seg = r.render()[..., 0]
    finally:
        r.close()
    return np.where(seg >= 0, m.geom_bodyid[np.clip(seg, 0, None)], -1)


def object_visibility(world: Any) -> dict[str, float]:
    """Per object, the fraction of its pixels the robot arm leaves visible (1: none
    hidden); 0 for an object out of view or cut by the image border."""
    seen = _segmentation(world, hide_robot=False)
    free = _segmentation(world, hide_robot=True)
    out: dict[str, float] = {}
    for oid, b in world.object_body.items():
        mask = free == b
        n_free = int(mask.sum())
        border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
        out[oid] = 0.0 if n_free == 0 or border else float((seen == b).sum()) / n_free
    return out


def _visible_objects(world: Any, min_pixels: int = 150, min_fraction: float = 0.5
                     ) -> set[str]:
    """Objects the camera sees whole enough to be measured: enough pixels, not cut by the
    image border, at least min_fraction of them not hidden behind the robot arm."""
    seen = _segmentation(world, hide_robot=False)
    vis = object_visibility(world)
    return {oid for oid, b in world.object_body.items()
            if vis[oid] >= min_fraction and int((seen == b).sum()) >= min_pixels}


def _match(perceived: tuple[SceneObject, ...], truth: SceneObject, gate_m: float = 0.05
           ) -> SceneObject | None:
    best = min(perceived, default=None,
               key=lambda o: np.hypot(o.position[0] - truth.position[0],
                                      o.position[1] - truth.position[1]))
    if best is None or np.hypot(best.position[0] - truth.position[0],
                                best.position[1] - truth.position[1]) > gate_m:
        return None
    return best


def _world(layout: str, seed: int, camera: Any | None = None) -> Any:
    """A SimWorld of a named layout, optionally seen from another camera (a CameraSpec)."""
    import dataclasses

    from nmm_hri.sim.layouts import make_layout
    from nmm_hri.sim.world import SimWorld

    spec = make_layout(layout, seed)
    if camera is not None:
        spec = dataclasses.replace(spec, camera=camera)
    return SimWorld(spec, seed)


def bench_objects(layouts: int = 10, seed: int = 0, self_filter: str = "capsules",
                  camera: Any | None = None) -> dict[str, Any]:
    """Objects on seeded random layouts. self_filter: "capsules" (the arm from its joint
    angles, as on real hardware), "mask" (the simulator's segmentation) or "none"."""

    pos_err: list[float] = []
    size_err: list[float] = []
    found = total = correct = hidden = unmatched = 0
    colour_ok = 0
    per_class: dict[str, list[int]] = {}
    ms: list[float] = []
    for k in Bar(range(layouts), desc="bench perception: objects", unit="layout"):
        with _world("random", seed + k, camera) as world:
            frame = world.render_rgbd(noise=True)
            visible = _visible_objects(world)
            hidden += sum(1 for oid in world.object_body if oid not in visible)
            perception = Perception(PerceptionConfig(people=False))
            q = world.data.qpos[:6].copy() if self_filter == "capsules" else None
            mask = robot_mask_from_segmentation(world) if self_filter == "mask" else None
            t0 = time.perf_counter()
            result = perception.process(frame, robot_q=q, robot_mask=mask)
            ms.append((time.perf_counter() - t0) * 1e3)
            truths = world.scene_state().objects
            unmatched += sum(1 for o in result.objects if _match(truths, o) is None)
            for truth in truths:
                if truth.id not in visible or truth.width_m < 0.03:
                    continue
                total += 1
                m = _match(result.objects, truth)
                if m is None:
                    continue
                found += 1
                stats = per_class.setdefault(truth.cls, [0, 0])
                stats[1] += 1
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
        "objects_not_scored_hidden_or_cut": hidden,
        "object_position_error_m_median": float(np.median(pos_err)) if pos_err else None,
        "object_position_error_m_p90": float(np.percentile(pos_err, 90)) if pos_err else None,
        "object_size_error_m_median": float(np.median(size_err)) if size_err else None,
        "classification_accuracy": correct / max(found, 1),
        "colour_accuracy": colour_ok / max(found, 1),
        # per class over the objects found, like classification_accuracy
        "classification_accuracy_per_class": {c: s[0] / max(s[1], 1)
                                              for c, s in sorted(per_class.items())},
        # detections farther than the match gate from every object: mostly the visible
        # sliver of an object the arm hides (it is not scored), else a phantom
        "object_unmatched_detections": unmatched,
        "objects_ms_median": float(np.median(ms)) if ms else None,
    }


def bench_pointing(trials: int = 200, seed: int = 0, frames_per_trial: int = 4,
                   lux: float | None = None, camera: Any | None = None,
                   config: PerceptionConfig | None = None, frame_rate_hz: float = 15.0
                   ) -> dict[str, Any]:
    """Clutter trials: the pointed cup among six, optionally at an illuminance (lux);
    frames_per_trial frames at frame_rate_hz from 0.3 s into the hold."""

    rng = np.random.default_rng(seed)
    angle_err: list[float] = []
    correct = 0
    statuses: dict[str, int] = {}
    failures: list[dict[str, Any]] = []
    stage: dict[str, list[float]] = {"enhance_ms": [], "objects_ms": [], "pose_ms": [],
                                     "lift_ms": [], "second_person_ms": [], "total_ms": []}
    segmented: list[float] = []  # objects_ms of the frames that were segmented
    label = "" if lux is None else f" at {lux:g} lux"
    with _world("six_cups", seed, camera) as world, \
            Perception(config, seed=seed) as perception:
        cups = world.scene_state().objects
        for _ in Bar(range(trials), desc=f"bench perception: pointing{label}", unit="trial"):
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
                skipped = perception.objects_skipped
                res = perception.process(frame, robot_q=world.data.qpos[:6].copy())
                if perception.objects_skipped == skipped:
                    segmented.append(res.timings.objects_ms)
                statuses[res.person_status.value] = statuses.get(res.person_status.value, 0) + 1
                for key in ("enhance_ms", "objects_ms", "pose_ms", "lift_ms",
                            "second_person_ms"):
                    stage[key].append(getattr(res.timings, key))
                stage["total_ms"].append(res.timings.total_ms)
                objects = res.objects
                if res.ray is not None:
                    rays.append(res.ray)
                    truth = world.pointing_ray()
                    angle_err.append(angle_between_deg(res.ray.direction, truth.direction))
                world.advance(1.0 / frame_rate_hz)
            perceived_cups = [o for o in objects if o.cls == "cup"] or list(objects)
            choice = resolve_deictic(rays, perceived_cups, max_distance_m=0.2,
                                     min_separation=0.5)
            chosen = next((o for o in perceived_cups if o.id == choice.object_id), None)
            ok = False
            if chosen is not None:
                nearest = min(cups, key=lambda c: float(np.linalg.norm(
                    np.subtract(c.position, chosen.position))))
                ok = nearest.id == target.id
                correct += ok
            if not ok:
                failures.append({"target": target.id, "chosen": choice.object_id,
                                 "reason": choice.reason,
                                 "cups_seen": len(perceived_cups), "rays": len(rays)})
            world.advance(1.0)  # lower the arm
    return {
        "trials": trials,
        "selection_accuracy": correct / max(trials, 1),
        "ray_angle_error_deg_median": float(np.median(angle_err)) if angle_err else None,
        "ray_angle_error_deg_p90": float(np.percentile(angle_err, 90)) if angle_err else None,
        "person_status_counts": statuses,
        "failures": failures,
        "stage_ms_median": {k: float(np.median(v)) if v else None for k, v in stage.items()},
        # the tracker keeps the objects of an unchanged scene (a held pose): the table is
        # segmented on this fraction of frames, taking objects_ms_when_segmented
        "objects_segmented_fraction": len(segmented) / max(len(stage["total_ms"]), 1),
        "objects_ms_when_segmented_median": float(np.median(segmented)) if segmented
        else None,
    }


LOW_LIGHT_FRAMES_PER_TRIAL = 12  # see run_perception_bench
LOW_LIGHT_FRAME_RATE_HZ = 30.0


def run_perception_bench(trials: int = 200, seed: int = 0, *, object_layouts: int = 20,
                         lux_levels: tuple[float, ...] = tuple(map(float, LUX_LEVELS)),
                         lux_trials: int = 20, frames_per_trial: int = 4,
                         lux_frames_per_trial: int = LOW_LIGHT_FRAMES_PER_TRIAL,
                         lux_frame_rate_hz: float = LOW_LIGHT_FRAME_RATE_HZ
                         ) -> dict[str, Any]:
    """Everything issue 4 asks for, as one JSON-able dict (640x480, this machine).

    The low-light trials take the camera's own 30 fps, 12 frames (0.37 s of the 1.2 s
    hold): in the dark, averaging frames while the person holds still is what makes them
    visible, so the frame rate matters there; and the span must pass the lifter's 0.35 s
    "still" window, or the one still ray left decides alone (8 frames did that: 0.8 at
    100 lux, every miss "between" two cups)."""
    t0 = time.perf_counter()
    objects = bench_objects(object_layouts, seed)
    pointing = bench_pointing(trials, seed, frames_per_trial)
    low: dict[str, float] = {}
    low_status: dict[str, dict[str, int]] = {}
    for lux in lux_levels:
        r = bench_pointing(lux_trials, seed + 7, lux_frames_per_trial, lux=lux,
                           frame_rate_hz=lux_frame_rate_hz)
        low[f"{lux:g}"] = r["selection_accuracy"]
        low_status[f"{lux:g}"] = r["person_status_counts"]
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
        "objects_segmented_fraction": pointing["objects_segmented_fraction"],
        "objects_ms_when_segmented_median": pointing["objects_ms_when_segmented_median"],
        "low_light_trials_per_level": lux_trials,
        "low_light_frames_per_trial": lux_frames_per_trial,
        "low_light_frame_rate_hz": lux_frame_rate_hz,
        "low_light_selection_accuracy": low,
        "low_light_person_status_counts": low_status,
        "bench_wall_s": time.perf_counter() - t0,
    }
