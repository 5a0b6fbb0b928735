"""SimWorld: the MuJoCo tabletop as the rest of the system sees it.

It owns the model and data, steps physics, poses the scripted human, reports the
simulator's truth as a SceneState, and renders the RGB-D camera and a side view.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import (
    CameraIntrinsics,
    PointingRay,
    RGBDFrame,
    SceneObject,
    SceneState,
    Skeleton,
    vec3,
)
from nmm_hri.sim.gl_backend import configure_gl_backend
from nmm_hri.sim.human import SimHuman
from nmm_hri.sim.layouts import make_layout
from nmm_hri.sim.scene import SceneSpec, build_mjcf, look_at_xyaxes
from nmm_hri.vocabulary import default_vocabulary

configure_gl_backend()  # EGL, else OSMesa, when headless and MUJOCO_GL unset

import mujoco  # noqa: E402  (after the GL backend is chosen)

StepHook = Callable[["SimWorld"], None]

ROBOT_BODY_NAMES = ("base", "shoulder", "upper_arm", "forearm", "wrist1", "wrist2", "wrist3",
                    "flange", "finger_left", "finger_right")


@dataclass(frozen=True)
class DepthNoise:
    """D435-like depth errors: RMS grows with the square of the distance; holes at random
    and beyond the range. sigma(z) = base_m + quad_per_m * z**2."""

    base_m: float = 0.001
    quad_per_m: float = 0.002
    hole_fraction: float = 0.01
    max_range_m: float = 6.0


class SimWorld:
    """The simulated tabletop.

    SimWorld(layout="default", seed=0): layout is a name from sim.layouts (or a SceneSpec);
    seed drives random layouts, depth noise and the human's pointing noise.
    """

    def __init__(
        self,
        layout: str | SceneSpec = "default",
        seed: int = 0,
        *,
        depth_noise: DepthNoise | None = None,
    ) -> None:
        self.layout_name = layout if isinstance(layout, str) else "custom"
        self.seed = seed
        self.spec = make_layout(layout, seed) if isinstance(layout, str) else layout
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(self.spec))
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        self.human = SimHuman(self.spec.human, seed=seed)
        self.depth_noise = depth_noise
        self._rng = np.random.default_rng(seed + 1000)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._step_hooks: list[StepHook] = []
        self._frame_hooks: list[tuple[float, Callable[[SimWorld], None], list[float]]] = []
        self._vocab = default_vocabulary()
        m = self.model
        self.objects = {o.id: o for o in self.spec.objects}
        self.object_body: dict[str, int] = {
            oid: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, oid) for oid in self.objects}
        self.body_object: dict[int, str] = {b: oid for oid, b in self.object_body.items()}
        self.robot_bodies = frozenset(
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ROBOT_BODY_NAMES)
        self.pad_geoms = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "g_pad_left"),
                          mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "g_pad_right"))
        self.water: dict[str, list[int]] = {}
        for b in range(m.nbody):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or ""
            if name.startswith("water_"):
                owner = name[len("water_"):].rsplit("_", 1)[0]
                self.water.setdefault(owner, []).append(b)
        self.water_bodies = frozenset(b for bs in self.water.values() for b in bs)
        self.table_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
        self.tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self._mocap_upper = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                                 "h_r_upper")])
        self._mocap_fore = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                                "h_r_fore")])
        self.rgbd_camera = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "rgbd")
        self._update_human()
        mujoco.mj_forward(self.model, self.data)
        self.settle(0.3)

    # ------------------------------------------------------------------ time

    @property
    def time(self) -> float:
        """Session time in seconds (the physics clock)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def step(self, n: int = 1) -> None:
        """Advance physics n steps, posing the human and calling the hooks."""
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            if self.human.gestures:
                self._update_human()
            for hook in self._step_hooks:
                hook(self)
            if self._frame_hooks:
                t = self.time
                for period, fn, next_t in self._frame_hooks:
                    if t + 1e-9 >= next_t[0]:
                        next_t[0] += period
                        fn(self)

    def advance(self, seconds: float) -> None:
        self.step(max(1, round(seconds / self.timestep)))

    def settle(self, seconds: float = 0.3) -> None:
        self.advance(seconds)

    def add_step_hook(self, hook: StepHook) -> None:
        """hook(world) after every physics step (keep it cheap)."""
        self._step_hooks.append(hook)

    def remove_step_hook(self, hook: StepHook) -> None:
        self._step_hooks.remove(hook)

    def add_frame_hook(self, fn: Callable[[SimWorld], None], period_s: float = 0.1) -> None:
        """fn(world) every period_s of simulated time, e.g. to record video frames."""
        self._frame_hooks.append((period_s, fn, [self.time]))

    def clear_frame_hooks(self) -> None:
        self._frame_hooks.clear()

    def _update_human(self) -> None:
        p_u, q_u, p_f, q_f = self.human.mocap_poses(self.time)
        self.data.mocap_pos[self._mocap_upper] = p_u
        self.data.mocap_quat[self._mocap_upper] = q_u
        self.data.mocap_pos[self._mocap_fore] = p_f
        self.data.mocap_quat[self._mocap_fore] = q_f

    # ------------------------------------------------------------------ truth

    def object_pose(self, object_id: str) -> tuple[npt.NDArray[np.float64],
                                                   npt.NDArray[np.float64]]:
        """(position of the body origin = centre of its base, 3x3 rotation), base frame."""
        b = self.object_body[object_id]
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def object_aabb(self, object_id: str) -> tuple[npt.NDArray[np.float64],
                                                   npt.NDArray[np.float64]]:
        """Axis-aligned bounding box (min, max) of the object's geoms in the base frame."""
        m, d = self.model, self.data
        b = self.object_body[object_id]
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        start, num = m.body_geomadr[b], m.body_geomnum[b]
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        for g in range(start, start + num):
            centre = m.geom_aabb[g, :3]
            half = m.geom_aabb[g, 3:]
            R = d.geom_xmat[g].reshape(3, 3)
            corners = (centre + signs * half) @ R.T + d.geom_xpos[g]
            lo = np.minimum(lo, corners.min(axis=0))
            hi = np.maximum(hi, corners.max(axis=0))
        return lo, hi

    def upright(self, object_id: str, max_tilt_deg: float = 20.0) -> bool:
        _, R = self.object_pose(object_id)
        return float(R[2, 2]) >= math.cos(math.radians(max_tilt_deg))

    def scene_object(self, object_id: str) -> SceneObject:
        o = self.objects[object_id]
        lo, hi = self.object_aabb(object_id)
        centre = (lo + hi) / 2.0
        if self.upright(object_id):
            width = o.kind.width
        else:
            width = float(min(hi[0] - lo[0], hi[1] - lo[1]))
        return SceneObject(
            id=o.id, cls=o.cls, colour=o.colour, position=vec3(centre),
            height_m=float(hi[2] - lo[2]), width_m=float(width),
            is_container=o.kind.is_container or self._vocab.is_container_class(o.cls),
        )

    def scene_state(self, holding: str | None = None) -> SceneState:
        """The simulator's truth: every object (bounding-box centre, height, graspable
        width) and what the gripper holds (found from contacts unless given)."""
        if holding is None:
            holding = self.held_object()
        objs = tuple(self.scene_object(oid) for oid in self.objects)
        return SceneState(objects=objs, holding=holding)

    def contacts(self) -> list[tuple[int, int, int, int]]:
        """Active contacts as (geom1, geom2, body1, body2)."""
        d, m = self.data, self.model
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            out.append((g1, g2, int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])))
        return out

    def robot_object_contacts(self) -> set[tuple[str, str]]:
        """(robot geom name, object id) pairs touching now (water is ignored)."""
        m = self.model
        out: set[tuple[str, str]] = set()
        for g1, g2, b1, b2 in self.contacts():
            for rg, rb, ob in ((g1, b1, b2), (g2, b2, b1)):
                if rb in self.robot_bodies and ob in self.body_object:
                    name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, rg) or str(rg)
                    out.add((name, self.body_object[ob]))
        return out

    def held_object(self) -> str | None:
        """The object both finger pads touch, if any."""
        left, right = self.pad_geoms
        touching: dict[int, set[int]] = {left: set(), right: set()}
        for g1, g2, b1, b2 in self.contacts():
            if g1 in touching and b2 in self.body_object:
                touching[g1].add(b2)
            if g2 in touching and b1 in self.body_object:
                touching[g2].add(b1)
        both = touching[left] & touching[right]
        if not both:
            return None
        return self.body_object[min(both)]

    def water_positions(self, owner: str) -> npt.NDArray[np.float64]:
        """(N, 3) positions of the water spheres that started in `owner`."""
        return np.array([self.data.xpos[b] for b in self.water.get(owner, [])]).reshape(-1, 3)

    def all_water_positions(self) -> npt.NDArray[np.float64]:
        return np.array([self.data.xpos[b] for b in sorted(self.water_bodies)]).reshape(-1, 3)

    def points_inside(self, container_id: str, points: npt.NDArray[np.float64]) -> int:
        """How many points lie inside the container's interior (its local frame)."""
        if len(points) == 0:
            return 0
        o = self.objects[container_id]
        p, R = self.object_pose(container_id)
        local = (points - p) @ R
        k = o.kind
        if k.shape == "open_box":
            inside = ((np.abs(local[:, 0]) < k.radius) & (np.abs(local[:, 1]) < k.half_y)
                      & (local[:, 2] > -0.01) & (local[:, 2] < k.height + 0.01))
        else:
            inside = ((np.hypot(local[:, 0], local[:, 1]) < k.radius)
                      & (local[:, 2] > -0.01) & (local[:, 2] < k.height + 0.01))
        return int(np.count_nonzero(inside))

    def tcp_pose(self) -> npt.NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.tcp_site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.tcp_site]
        return T

    def skeleton(self, t: float | None = None) -> Skeleton:
        """Ground-truth human keypoints (now unless t is given)."""
        return self.human.skeleton(self.time if t is None else t)

    def pointing_ray(self, t: float | None = None) -> PointingRay:
        return self.human.pointing_ray(self.time if t is None else t)

    # ------------------------------------------------------------------ snapshots

    def snapshot(self) -> dict[str, npt.NDArray[np.float64]]:
        d = self.data
        return {"qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "ctrl": d.ctrl.copy(),
                "act": d.act.copy(), "time": np.array([d.time]),
                "mocap_pos": d.mocap_pos.copy(), "mocap_quat": d.mocap_quat.copy()}

    def restore(self, snap: dict[str, npt.NDArray[np.float64]]) -> None:
        d = self.data
        d.qpos[:] = snap["qpos"]
        d.qvel[:] = snap["qvel"]
        d.ctrl[:] = snap["ctrl"]
        d.act[:] = snap["act"]
        d.time = float(snap["time"][0])
        d.mocap_pos[:] = snap["mocap_pos"]
        d.mocap_quat[:] = snap["mocap_quat"]
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ rendering

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, height, width)
        return self._renderers[key]

    def camera_intrinsics(self) -> CameraIntrinsics:
        cam = self.spec.camera
        f = cam.fx
        return CameraIntrinsics(cam.width, cam.height, f, f, (cam.width - 1) / 2.0,
                                (cam.height - 1) / 2.0)

    def T_base_camera(self) -> npt.NDArray[np.float64]:
        """Camera optical frame (x right, y down, z forward) -> base frame."""
        cam = self.spec.camera
        x, y = look_at_xyaxes(cam.pos, cam.target)
        f = np.cross(y, x)  # = -(MuJoCo camera z) = viewing direction
        T = np.eye(4)
        T[:3, 0] = x
        T[:3, 1] = -y
        T[:3, 2] = f
        T[:3, 3] = cam.pos
        return T

    def render_rgbd(self, noise: bool | None = None) -> RGBDFrame:
        """One colour + metric depth frame from the D435i-like camera (one render pass).

        noise: add depth noise and holes (default: when the world has a DepthNoise)."""
        cam = self.spec.camera
        r = self._renderer(cam.width, cam.height)
        r.update_scene(self.data, camera="rgbd")
        rgb, depth = _render_rgb_and_depth(r, self.model)
        if noise is None:
            noise = self.depth_noise is not None
        if noise:
            depth = self._noisy(depth, self.depth_noise or DepthNoise())
        return RGBDFrame(colour=rgb, depth_m=depth, intrinsics=self.camera_intrinsics(),
                         T_base_camera=self.T_base_camera(), t=self.time)

    def _noisy(self, depth: npt.NDArray[np.float32], n: DepthNoise) -> npt.NDArray[np.float32]:
        z = depth.astype(np.float64)
        sigma = n.base_m + n.quad_per_m * z * z
        z = z + self._rng.normal(0.0, 1.0, z.shape) * sigma
        holes = self._rng.random(z.shape) < n.hole_fraction
        z[holes | (z > n.max_range_m) | (depth <= 0)] = 0.0
        return z.astype(np.float32)

    def render_side(self, width: int = 640, height: int = 480) -> npt.NDArray[np.uint8]:
        """RGB from the side camera (for videos)."""
        r = self._renderer(width, height)
        r.update_scene(self.data, camera="side")
        return np.asarray(r.render(), dtype=np.uint8)

    def render_camera_rgb(self, width: int = 640, height: int = 480) -> npt.NDArray[np.uint8]:
        r = self._renderer(width, height)
        r.update_scene(self.data, camera="rgbd")
        return np.asarray(r.render(), dtype=np.uint8)

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _render_rgb_and_depth(renderer: mujoco.Renderer, model: mujoco.MjModel
                          ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]:
    """Colour and metric depth from ONE render pass (MuJoCo 4 uses a reversed depth
    buffer; the conversion is the one mujoco.Renderer uses)."""
    h, w = renderer.height, renderer.width
    rgb = np.empty((h, w, 3), dtype=np.uint8)
    raw = np.empty((h, w), dtype=np.float32)
    ctx = renderer._mjr_context
    gl = renderer._gl_context
    if gl:
        gl.make_current()
    mujoco.mjr_render(renderer._rect, renderer._scene, ctx)
    mujoco.mjr_readPixels(rgb, raw, renderer._rect, ctx)
    extent = model.stat.extent
    znear = np.float32(model.vis.map.znear * extent)
    zfar = np.float32(model.vis.map.zfar * extent)
    c_coef = -(zfar + znear) / (zfar - znear)
    d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
    c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
    d_coef = np.float32(-0.5) * d_coef
    depth = (d_coef / (raw.astype(np.float64) + c_coef)).astype(np.float32)
    depth[~np.isfinite(depth) | (depth > zfar * 0.999)] = 0.0
    return np.flipud(rgb).copy(), np.flipud(depth).copy()
