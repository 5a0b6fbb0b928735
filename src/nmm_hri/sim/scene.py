"""The MuJoCo tabletop, built in code: UR3e + two-finger gripper, table, objects, camera, human.

Frames: the world frame is the UR3e base frame. The table top is the plane z = 0; the
arm faces +x, the user sits across the table at x ~ 1.0 m facing -x (their right hand is
on +y). Every number is explained in sim/README.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from nmm_hri.api import GRIPPER_MAX_OPENING_M
from nmm_hri.robot.geometry import HOUSING_SCALE, LINK_RADII_M
from nmm_hri.robot.kinematics import (
    DH_A,
    DH_ALPHA,
    DH_D,
    JOINT_LIMIT_RAD,
    JOINT_MAX_TORQUE_NM,
    LINK_COMS_M,
    LINK_MASSES_KG,
    Q_HOME,
    TCP_OFFSET_M,
    dh_transform,
    rot_y,
    rot_z,
)

TIMESTEP_S = 0.002
TABLE_TOP_Z = 0.0

# Gripper geometry along the flange z axis (metres).
COUPLING_LEN = 0.015
PALM_LEN = 0.06  # palm from z=0.015 to z=0.075
PAD_TOP_Z = COUPLING_LEN + PALM_LEN
PAD_LEN = 0.056  # pads from z=0.075 to z=0.131 (fingertips)
FINGERTIP_Z = PAD_TOP_Z + PAD_LEN
PAD_THICK = 0.012
PAD_DEPTH = 0.026
FINGER_FORCE_N = 35.0
TIP_BELOW_TCP = FINGERTIP_Z - TCP_OFFSET_M  # 0.011 m
PALM_BELOW_TCP = TCP_OFFSET_M - PAD_TOP_Z  # 0.045 m: how far the palm is above the TCP

# Contact bits: robot geoms collide with objects and the table, never with each other.
ROBOT_BITS = 'contype="2" conaffinity="1"'
WORLD_BITS = 'contype="1" conaffinity="3"'
NO_CONTACT = 'contype="0" conaffinity="0"'

COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.12, 0.12),
    "blue": (0.12, 0.28, 0.85),
    "green": (0.12, 0.65, 0.22),
    "yellow": (0.95, 0.82, 0.10),
    "white": (0.94, 0.94, 0.92),
    "orange": (0.95, 0.50, 0.10),
    "pink": (0.95, 0.55, 0.70),
    "brown": (0.50, 0.32, 0.18),
    "black": (0.12, 0.12, 0.13),
    "purple": (0.55, 0.20, 0.70),
    "grey": (0.55, 0.55, 0.57),
}


@dataclass(frozen=True)
class ObjectKind:
    """Shape and physics of one object class. Sizes in metres, mass in kg.

    radius: outer radius (round things) or half the x extent (boxes); half_y: half the y
    extent of boxes; grasp_width: what the fingers close across (the paper's b).
    """

    cls: str
    shape: str  # "vessel" (open cylinder), "disc", "box", "open_box"
    radius: float
    height: float
    mass: float
    wall: float = 0.006
    half_y: float = 0.0
    segments: int = 16
    is_container: bool = False
    friction: float = 0.8
    taper_deg: float = 0.0  # walls lean out by this much: the rim is wider than the base

    @property
    def width(self) -> float:
        if self.shape in ("box", "open_box"):
            return 2.0 * min(self.radius, self.half_y)
        return 2.0 * self.radius

    @property
    def footprint_radius(self) -> float:
        if self.shape in ("box", "open_box"):
            return math.hypot(self.radius, self.half_y)
        return self.radius


KINDS: dict[str, ObjectKind] = {
    "cup": ObjectKind("cup", "vessel", 0.035, 0.09, 0.12, is_container=True, taper_deg=5.0),
    "bowl": ObjectKind("bowl", "vessel", 0.07, 0.055, 0.30, segments=22, is_container=True),
    "plate": ObjectKind("plate", "disc", 0.085, 0.015, 0.30, friction=0.5),
    "bottle": ObjectKind("bottle", "vessel", 0.03, 0.15, 0.15, wall=0.005, segments=14,
                         is_container=True, taper_deg=3.0),
    "towel": ObjectKind("towel", "box", 0.04, 0.025, 0.06, half_y=0.0275, friction=1.0),
    "rubbish": ObjectKind("rubbish", "box", 0.02, 0.035, 0.02, half_y=0.02, friction=1.0),
    "bin": ObjectKind("bin", "open_box", 0.08, 0.12, 2.0, half_y=0.08, is_container=True),
}

WATER_RADIUS_M = 0.008
WATER_DENSITY = 1000.0


@dataclass(frozen=True)
class PlacedObject:
    """One object of a layout: id, class, colour, position of its base centre on the table
    (x, y) and yaw about z (radians); water: number of water spheres inside."""

    id: str
    cls: str
    colour: str
    x: float
    y: float
    yaw: float = 0.0
    water: int = 0

    @property
    def kind(self) -> ObjectKind:
        return KINDS[self.cls]


@dataclass(frozen=True)
class HumanSpec:
    """The seated user across the table (base frame, metres)."""

    x: float = 1.02
    y: float = 0.0
    shoulder_z: float = 0.30
    shoulder_half_width: float = 0.19
    upper_arm_m: float = 0.28
    forearm_m: float = 0.25
    hand_m: float = 0.08


@dataclass(frozen=True)
class CameraSpec:
    """A RealSense D435i-like colour stream: 640x480, vertical field of view 42.5 deg.

    Placed at the table's long side, level with its middle and 1.7 m from the user: it
    sees the whole tabletop, the user's head, and the pointing forearm side-on (a frontal
    view foreshortens it); the arm hides fewer objects than from behind the robot
    (6 of 72 objects over half hidden on 8 random layouts, against 12 from (-0.32, -0.98,
    0.92)), and the pointing ray's median error fell from 3.5 to 2.2 degrees."""

    pos: tuple[float, float, float] = (0.45, -1.45, 1.05)
    target: tuple[float, float, float] = (0.50, 0.05, 0.12)
    width: int = 640
    height: int = 480
    fovy_deg: float = 42.5

    @property
    def fx(self) -> float:
        return (self.height / 2.0) / math.tan(math.radians(self.fovy_deg) / 2.0)


@dataclass(frozen=True)
class SceneSpec:
    objects: tuple[PlacedObject, ...]
    human: HumanSpec = field(default_factory=HumanSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)


# ----------------------------------------------------------------------------- helpers


def _f(values: Sequence[float] | npt.NDArray[np.float64]) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _quat_from_matrix(R: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).reshape(9))
    return q


def look_at_xyaxes(pos: Sequence[float], target: Sequence[float]) -> tuple[
        npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """MuJoCo camera x (right) and y (up) axes for a camera at pos looking at target."""
    f = np.asarray(target, float) - np.asarray(pos, float)
    f /= np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    return x, y


def _rgba(colour: str, alpha: float = 1.0) -> str:
    r, g, b = COLOURS[colour]
    return f"{r} {g} {b} {alpha}"


# ----------------------------------------------------------------------------- robot


def _robot_xml() -> str:
    """UR3e chain from the DH table. Body i carries joint i about its local z; the next
    body sits at the DH transform Tz(d) Tx(a) Rx(alpha)."""
    radii = LINK_RADII_M
    damping = (8.0, 8.0, 4.0, 1.0, 1.0, 0.5)
    armature = (0.3, 0.3, 0.15, 0.05, 0.05, 0.05)
    names = ("shoulder", "upper_arm", "forearm", "wrist1", "wrist2", "wrist3")
    open_tags: list[str] = []
    close_tags: list[str] = []
    pos = np.zeros(3)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    for i in range(6):
        d, a, alpha = DH_D[i], DH_A[i], DH_ALPHA[i]
        T_local = dh_transform(0.0, d, a, alpha)  # body frame -> DH frame i
        com = T_local[:3, :3] @ np.asarray(LINK_COMS_M[i]) + T_local[:3, 3]
        m = LINK_MASSES_KG[i]
        r = radii[i]
        length = max(abs(a), abs(d), 0.08)
        ixx = m * (3 * r * r + length * length) / 12.0
        izz = m * r * r / 2.0
        geoms: list[str] = []
        grey = "0.72 0.74 0.78 1"
        blue = "0.20 0.45 0.75 1"
        if i == 0:
            geoms.append(f'<geom name="g_shoulder" type="cylinder" size="{r} 0.045" '
                         f'pos="0 0 {d - 0.005}" rgba="{blue}" {ROBOT_BITS}/>')
        elif i in (1, 2):
            off = 0.12 if i == 1 else 0.03
            geoms.append(f'<geom name="g_{names[i]}" type="capsule" size="{r}" '
                         f'fromto="0 0 {off} {a * 0.97} 0 {off}" rgba="{grey}" {ROBOT_BITS}/>')
            housing = r * HOUSING_SCALE
            geoms.append(f'<geom name="g_{names[i]}_joint" type="cylinder" size="{housing} '
                         f'{0.05 if i == 1 else 0.045}" pos="0 0 {off}" rgba="{blue}" '
                         f'{ROBOT_BITS}/>')
        elif i == 3:
            geoms.append(f'<geom name="g_wrist1" type="cylinder" size="{r} 0.04" '
                         f'pos="0 0 {d - 0.03}" rgba="{blue}" {ROBOT_BITS}/>')
        elif i == 4:
            geoms.append(f'<geom name="g_wrist2" type="cylinder" size="{r} 0.04" '
                         f'pos="0 0 {d - 0.025}" rgba="{blue}" {ROBOT_BITS}/>')
        else:
            geoms.append(f'<geom name="g_wrist3" type="cylinder" size="{r} 0.02" '
                         f'pos="0 0 {d - 0.02}" rgba="{grey}" {ROBOT_BITS}/>')
        open_tags.append(
            f'<body name="{names[i]}" pos="{_f(pos)}" quat="{_f(quat)}" gravcomp="1">'
            f'<inertial pos="{_f(com)}" mass="{m}" diaginertia="{ixx:.5g} {ixx:.5g} {izz:.5g}"/>'
            f'<joint name="j{i + 1}" type="hinge" axis="0 0 1" range="{-JOINT_LIMIT_RAD:.6f} '
            f'{JOINT_LIMIT_RAD:.6f}" damping="{damping[i]}" armature="{armature[i]}"/>'
            + "".join(geoms)
        )
        close_tags.append("</body>")
        pos = T_local[:3, 3]
        quat = _quat_from_matrix(T_local[:3, :3])
    flange = (
        f'<body name="flange" pos="{_f(pos)}" quat="{_f(quat)}" gravcomp="1">'
        f'<site name="flange" size="0.005" rgba="1 0 0 0"/>'
        f'<site name="tcp" pos="0 0 {TCP_OFFSET_M}" size="0.004" rgba="1 0 0 0"/>'
        f'<inertial pos="0 0 0.05" mass="0.9" diaginertia="0.001 0.001 0.0008"/>'
        f'<geom name="g_coupling" type="cylinder" size="0.037 {COUPLING_LEN / 2}" '
        f'pos="0 0 {COUPLING_LEN / 2}" rgba="0.15 0.15 0.15 1" {ROBOT_BITS}/>'
        f'<geom name="g_palm" type="box" size="0.011 0.055 {PALM_LEN / 2}" '
        f'pos="0 0 {COUPLING_LEN + PALM_LEN / 2}" rgba="0.2 0.2 0.22 1" {ROBOT_BITS}/>'
        + _finger_xml("left", 1.0)
        + _finger_xml("right", -1.0)
        + "</body>"
    )
    base = (
        '<body name="base" pos="0 0 0">'
        f'<geom name="g_base" type="cylinder" size="0.064 0.025" pos="0 0 0.025" '
        f'rgba="0.2 0.45 0.75 1" {ROBOT_BITS}/>'
        + "".join(open_tags) + flange + "".join(reversed(close_tags)) + "</body>"
    )
    return base


def _finger_xml(side: str, sign: float) -> str:
    half_open = GRIPPER_MAX_OPENING_M / 2.0
    lo, hi = (0.0, half_open)
    axis = f"0 {sign} 0"
    cz = PAD_TOP_Z + PAD_LEN / 2.0
    return (
        f'<body name="finger_{side}" pos="0 0 0" gravcomp="1">'
        f'<inertial pos="0 {sign * 0.02} {cz}" mass="0.05" diaginertia="2e-5 2e-5 1e-5"/>'
        f'<joint name="finger_{side}" type="slide" axis="{axis}" range="{lo} {hi}" '
        f'damping="2" armature="0.01"/>'
        f'<geom name="g_pad_{side}" type="box" size="{PAD_DEPTH / 2} {PAD_THICK / 2} '
        f'{PAD_LEN / 2}" pos="0 {sign * PAD_THICK / 2} {cz}" friction="1.5 0.02 0.002" '
        f'condim="4" solref="0.004 1" solimp="0.95 0.99 0.001" '
        f'rgba="0.1 0.1 0.1 1" {ROBOT_BITS}/>'
        f'<geom name="g_rail_{side}" type="box" size="0.01 0.008 0.008" '
        f'pos="0 {sign * 0.012} {PAD_TOP_Z - 0.006}" rgba="0.3 0.3 0.3 1" {ROBOT_BITS}/>'
        "</body>"
    )


def _actuator_xml() -> str:
    kp = (2500.0, 2500.0, 1500.0, 400.0, 400.0, 200.0)
    kv = (120.0, 120.0, 60.0, 12.0, 12.0, 5.0)
    parts = []
    for i in range(6):
        tau = JOINT_MAX_TORQUE_NM[i]
        parts.append(
            f'<position name="a{i + 1}" joint="j{i + 1}" kp="{kp[i]}" kv="{kv[i]}" '
            f'ctrlrange="{-JOINT_LIMIT_RAD:.6f} {JOINT_LIMIT_RAD:.6f}" '
            f'forcerange="{-tau} {tau}"/>'
        )
    half_open = GRIPPER_MAX_OPENING_M / 2.0
    for side in ("left", "right"):
        parts.append(
            f'<position name="a_finger_{side}" joint="finger_{side}" kp="3000" kv="30" '
            f'ctrlrange="0 {half_open}" forcerange="{-FINGER_FORCE_N} {FINGER_FORCE_N}"/>'
        )
    return "<actuator>" + "".join(parts) + "</actuator>"


# ----------------------------------------------------------------------------- objects


def _vessel_geoms(name: str, kind: ObjectKind, rgba: str) -> str:
    """An open, slightly tapered cylinder: a bottom disc and `segments` wall boxes (6 mm
    walls, FACTS.md). radius is the rim's outer radius; the walls lean out by taper_deg, as
    real cups do, which also lets the water spheres roll out at a 90 degree tilt."""
    r, h, t, n = kind.radius, kind.height, kind.wall, kind.segments
    taper = math.radians(kind.taper_deg)
    r_top_mid = r - t / 2.0
    r_bot_mid = r_top_mid - (h - t) * math.tan(taper)
    r_mid = (r_top_mid + r_bot_mid) / 2.0
    half_w = r_top_mid * math.tan(math.pi / n) * 1.08
    half_h = (h - t) / 2.0 / math.cos(taper)
    r_bottom = r_bot_mid + t / 2.0
    parts = [
        f'<geom name="{name}_bottom" type="cylinder" size="{r_bottom:.5f} {t / 2}" '
        f'pos="0 0 {t / 2}" rgba="{rgba}" friction="{kind.friction} 0.01 0.001" {WORLD_BITS}/>'
    ]
    for k in range(n):
        a = 2.0 * math.pi * k / n
        quat = _quat_from_matrix(rot_z(a) @ rot_y(taper))
        parts.append(
            f'<geom name="{name}_wall{k}" type="box" size="{t / 2} {half_w:.5f} {half_h:.5f}" '
            f'pos="{r_mid * math.cos(a):.5f} {r_mid * math.sin(a):.5f} {t + (h - t) / 2:.5f}" '
            f'quat="{_f(quat)}" rgba="{rgba}" friction="{kind.friction} 0.01 0.001" '
            f'{WORLD_BITS}/>'
        )
    return "".join(parts)


def _open_box_geoms(name: str, kind: ObjectKind, rgba: str) -> str:
    hx, hy, h, t = kind.radius, kind.half_y, kind.height, kind.wall
    hz = (h - t) / 2.0
    zc = t + hz
    return (
        f'<geom name="{name}_bottom" type="box" size="{hx} {hy} {t / 2}" pos="0 0 {t / 2}" '
        f'rgba="{rgba}" {WORLD_BITS}/>'
        f'<geom name="{name}_wall0" type="box" size="{t / 2} {hy} {hz}" '
        f'pos="{hx - t / 2} 0 {zc}" rgba="{rgba}" {WORLD_BITS}/>'
        f'<geom name="{name}_wall1" type="box" size="{t / 2} {hy} {hz}" '
        f'pos="{-hx + t / 2} 0 {zc}" rgba="{rgba}" {WORLD_BITS}/>'
        f'<geom name="{name}_wall2" type="box" size="{hx} {t / 2} {hz}" '
        f'pos="0 {hy - t / 2} {zc}" rgba="{rgba}" {WORLD_BITS}/>'
        f'<geom name="{name}_wall3" type="box" size="{hx} {t / 2} {hz}" '
        f'pos="0 {-hy + t / 2} {zc}" rgba="{rgba}" {WORLD_BITS}/>'
    )


def _object_xml(obj: PlacedObject) -> str:
    kind = obj.kind
    rgba = _rgba(obj.colour)
    name = obj.id
    if kind.shape == "vessel":
        geoms = _vessel_geoms(name, kind, rgba)
    elif kind.shape == "open_box":
        geoms = _open_box_geoms(name, kind, rgba)
    elif kind.shape == "disc":
        geoms = (f'<geom name="{name}_body" type="cylinder" size="{kind.radius} '
                 f'{kind.height / 2}" pos="0 0 {kind.height / 2}" rgba="{rgba}" '
                 f'friction="{kind.friction} 0.01 0.001" {WORLD_BITS}/>')
    else:
        geoms = (f'<geom name="{name}_body" type="box" size="{kind.radius} {kind.half_y} '
                 f'{kind.height / 2}" pos="0 0 {kind.height / 2}" rgba="{rgba}" '
                 f'friction="{kind.friction} 0.01 0.001" {WORLD_BITS}/>')
    # explicit inertia: mass spread like a thin shell around the centre
    r = kind.footprint_radius
    h = kind.height
    ixx = kind.mass * (3 * r * r + h * h) / 12.0
    izz = kind.mass * r * r / 2.0
    body = (
        f'<body name="{name}" pos="{obj.x:.5f} {obj.y:.5f} {TABLE_TOP_Z + 0.0005}" '
        f'euler="0 0 {obj.yaw:.5f}">'
        f'<freejoint name="{name}_free"/>'
        f'<inertial pos="0 0 {h * 0.4:.4f}" mass="{kind.mass}" '
        f'diaginertia="{ixx:.3g} {ixx:.3g} {izz:.3g}"/>'
        + geoms + "</body>"
    )
    water = ""
    if obj.water and kind.shape == "vessel":
        water = _water_xml(obj)
    return body + water


def water_positions(obj: PlacedObject) -> list[tuple[float, float, float]]:
    """Initial positions of water spheres stacked inside a vessel (base frame)."""
    kind = obj.kind
    r_bottom = kind.radius - (kind.height - kind.wall) * math.tan(math.radians(kind.taper_deg))
    inner = r_bottom - kind.wall - WATER_RADIUS_M - 0.001
    out: list[tuple[float, float, float]] = []
    layer = 0
    while len(out) < obj.water:
        z = TABLE_TOP_Z + kind.wall + WATER_RADIUS_M + 0.001 + layer * 2.05 * WATER_RADIUS_M
        if inner < 1.3 * WATER_RADIUS_M:
            # a narrow vessel (the jug): two side by side per layer, turned each layer
            ring = []
            n_ring = 2
        else:
            ring = [(0.0, 0.0)] if inner < 2.1 * WATER_RADIUS_M else []
            n_ring = max(1, int(2 * math.pi * inner / (2.1 * WATER_RADIUS_M)))
        turn = layer * (math.pi / 2 if n_ring == 2 and not ring else 0.5)
        ring += [(inner * math.cos(2 * math.pi * k / n_ring + turn),
                  inner * math.sin(2 * math.pi * k / n_ring + turn))
                 for k in range(n_ring)]
        for dx, dy in ring:
            if len(out) < obj.water:
                out.append((obj.x + dx, obj.y + dy, z))
        layer += 1
    return out


def _water_xml(obj: PlacedObject) -> str:
    mass = WATER_DENSITY * 4.0 / 3.0 * math.pi * WATER_RADIUS_M ** 3
    parts = []
    for k, (x, y, z) in enumerate(water_positions(obj)):
        parts.append(
            f'<body name="water_{obj.id}_{k}" pos="{x:.5f} {y:.5f} {z:.5f}">'
            f'<freejoint/><geom type="sphere" size="{WATER_RADIUS_M}" mass="{mass:.5f}" '
            f'rgba="0.35 0.65 1.0 0.9" friction="0.03 0.001 0.0001" condim="3" priority="1" '
            f'{WORLD_BITS}/></body>'
        )
    return "".join(parts)


# ----------------------------------------------------------------------------- human


SKIN = "0.87 0.70 0.58 1"
SHIRT = "0.25 0.35 0.55 1"
HAIR = "0.30 0.20 0.12 1"


def _human_xml(h: HumanSpec) -> str:
    """A seated person facing -x: torso, head with a face, arms. The right upper arm and
    forearm are mocap bodies that `SimHuman` poses over time (they never collide)."""
    x, y, sz = h.x, h.y, h.shoulder_z
    hw = h.shoulder_half_width
    head_z = sz + 0.21
    face_x = x - 0.085  # front of the head (towards the robot)
    static = (
        '<body name="human" pos="0 0 0">'
        f'<geom name="h_torso" type="capsule" size="0.14" fromto="{x} {y} {sz - 0.42} '
        f'{x} {y} {sz - 0.06}" rgba="{SHIRT}" {NO_CONTACT}/>'
        f'<geom name="h_shoulders" type="capsule" size="0.055" fromto="{x} {y - hw} {sz} '
        f'{x} {y + hw} {sz}" rgba="{SHIRT}" {NO_CONTACT}/>'
        f'<geom name="h_neck" type="capsule" size="0.045" fromto="{x} {y} {sz} {x} {y} '
        f'{sz + 0.12}" rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_head" type="ellipsoid" size="0.085 0.075 0.1" pos="{x} {y} {head_z}" '
        f'rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_hair" type="ellipsoid" size="0.09 0.08 0.07" pos="{x + 0.02} {y} '
        f'{head_z + 0.045}" rgba="{HAIR}" {NO_CONTACT}/>'
        f'<geom name="h_eye_r_white" type="sphere" size="0.014" pos="{face_x + 0.008} '
        f'{y + 0.032} {head_z + 0.02}" rgba="1 1 1 1" {NO_CONTACT}/>'
        f'<geom name="h_eye_l_white" type="sphere" size="0.014" pos="{face_x + 0.008} '
        f'{y - 0.032} {head_z + 0.02}" rgba="1 1 1 1" {NO_CONTACT}/>'
        f'<geom name="h_eye_r" type="sphere" size="0.007" pos="{face_x - 0.004} {y + 0.032} '
        f'{head_z + 0.02}" rgba="0.1 0.1 0.15 1" {NO_CONTACT}/>'
        f'<geom name="h_eye_l" type="sphere" size="0.007" pos="{face_x - 0.004} {y - 0.032} '
        f'{head_z + 0.02}" rgba="0.1 0.1 0.15 1" {NO_CONTACT}/>'
        f'<geom name="h_brow_r" type="capsule" size="0.004" fromto="{face_x + 0.002} '
        f'{y + 0.018} {head_z + 0.042} {face_x + 0.004} {y + 0.048} {head_z + 0.04}" '
        f'rgba="{HAIR}" {NO_CONTACT}/>'
        f'<geom name="h_brow_l" type="capsule" size="0.004" fromto="{face_x + 0.002} '
        f'{y - 0.018} {head_z + 0.042} {face_x + 0.004} {y - 0.048} {head_z + 0.04}" '
        f'rgba="{HAIR}" {NO_CONTACT}/>'
        f'<geom name="h_nose" type="ellipsoid" size="0.018 0.012 0.022" pos="{face_x - 0.006} '
        f'{y} {head_z - 0.005}" rgba="0.82 0.62 0.52 1" {NO_CONTACT}/>'
        f'<geom name="h_mouth" type="box" size="0.005 0.024 0.006" pos="{face_x + 0.012} {y} '
        f'{head_z - 0.045}" rgba="0.65 0.15 0.18 1" {NO_CONTACT}/>'
        f'<geom name="h_ear_r" type="ellipsoid" size="0.012 0.008 0.022" pos="{x} '
        f'{y + 0.077} {head_z}" rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_ear_l" type="ellipsoid" size="0.012 0.008 0.022" pos="{x} '
        f'{y - 0.077} {head_z}" rgba="{SKIN}" {NO_CONTACT}/>'
        # left arm resting on the table edge
        f'<geom name="h_l_upper" type="capsule" size="0.042" fromto="{x} {y - hw} {sz} '
        f'{x - 0.05} {y - hw - 0.02} {sz - h.upper_arm_m}" rgba="{SHIRT}" {NO_CONTACT}/>'
        f'<geom name="h_l_fore" type="capsule" size="0.036" fromto="{x - 0.05} '
        f'{y - hw - 0.02} {sz - h.upper_arm_m} {x - 0.28} {y - hw + 0.04} '
        f'{sz - h.upper_arm_m + 0.03}" rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_hips" type="capsule" size="0.12" fromto="{x} {y - 0.12} {sz - 0.5} '
        f'{x} {y + 0.12} {sz - 0.5}" rgba="0.2 0.2 0.25 1" {NO_CONTACT}/>'
        f'<geom name="h_chair" type="box" size="0.22 0.25 0.02" pos="{x + 0.02} {y} '
        f'{sz - 0.64}" rgba="0.35 0.25 0.15 1" {NO_CONTACT}/>'
        "</body>"
    )
    # right arm: mocap bodies whose frame z axis runs along the segment, origin at its start
    arm = (
        f'<body name="h_r_upper" mocap="true" pos="{x} {y + hw} {sz}">'
        f'<geom name="h_r_upper" type="capsule" size="0.042" fromto="0 0 0 0 0 '
        f'{h.upper_arm_m}" rgba="{SHIRT}" {NO_CONTACT}/></body>'
        f'<body name="h_r_fore" mocap="true" pos="{x} {y + hw} {sz - h.upper_arm_m}">'
        f'<geom name="h_r_fore" type="capsule" size="0.035" fromto="0 0 0 0 0 {h.forearm_m}" '
        f'rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_r_hand" type="capsule" size="0.028" fromto="0 0 {h.forearm_m + 0.01} '
        f'0 0 {h.forearm_m + h.hand_m - 0.02}" rgba="{SKIN}" {NO_CONTACT}/>'
        f'<geom name="h_r_finger" type="capsule" size="0.011" fromto="0 0 '
        f'{h.forearm_m + h.hand_m - 0.02} 0 0 {h.forearm_m + h.hand_m + 0.03}" '
        f'rgba="{SKIN}" {NO_CONTACT}/></body>'
    )
    return static + arm


# ----------------------------------------------------------------------------- model


def build_mjcf(spec: SceneSpec) -> str:
    """The whole scene as an MJCF string."""
    cam = spec.camera
    cx, cy = look_at_xyaxes(cam.pos, cam.target)
    side_pos = (0.42, 1.45, 0.62)
    sx, sy = look_at_xyaxes(side_pos, (0.42, 0.0, 0.08))
    objects = "".join(_object_xml(o) for o in spec.objects)
    home = " ".join(f"{q:.6f}" for q in Q_HOME)
    return f"""
<mujoco model="nmm_hri_tabletop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP_S}" integrator="implicitfast" cone="elliptic" impratio="3"
          noslip_iterations="3" sleep_tolerance="0.0005">
    <flag sleep="enable"/>
  </option>
  <size memory="64M"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map znear="0.02" zfar="30"/>
  </visual>
  <default>
    <geom solref="0.004 1" solimp="0.9 0.95 0.001" friction="0.8 0.01 0.001"/>
  </default>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.55 0.52"
             rgb2="0.45 0.45 0.43" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.4 -0.3 2.0" dir="0 0.1 -1" diffuse="0.55 0.55 0.55"
           castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.75" material="floor"
          {WORLD_BITS}/>
    <geom name="table" type="box" size="0.55 0.72 0.02" pos="0.33 0 {TABLE_TOP_Z - 0.02}"
          rgba="0.78 0.74 0.68 1" friction="0.6 0.01 0.001" {WORLD_BITS}/>
    <geom name="table_leg0" type="box" size="0.03 0.03 0.365" pos="-0.18 -0.66 -0.405"
          rgba="0.4 0.35 0.3 1" {NO_CONTACT}/>
    <geom name="table_leg1" type="box" size="0.03 0.03 0.365" pos="-0.18 0.66 -0.405"
          rgba="0.4 0.35 0.3 1" {NO_CONTACT}/>
    <geom name="table_leg2" type="box" size="0.03 0.03 0.365" pos="0.84 -0.66 -0.405"
          rgba="0.4 0.35 0.3 1" {NO_CONTACT}/>
    <geom name="table_leg3" type="box" size="0.03 0.03 0.365" pos="0.84 0.66 -0.405"
          rgba="0.4 0.35 0.3 1" {NO_CONTACT}/>
    <camera name="rgbd" pos="{_f(cam.pos)}" xyaxes="{_f(cx)} {_f(cy)}" fovy="{cam.fovy_deg}"/>
    <camera name="side" pos="{_f(side_pos)}" xyaxes="{_f(sx)} {_f(sy)}" fovy="50"/>
    {_robot_xml()}
    {objects}
    {_human_xml(spec.human)}
  </worldbody>
  <contact>
    <exclude body1="base" body2="shoulder"/>
  </contact>
  {_actuator_xml()}
  <keyframe>
    <key name="home" qpos="{home} 0.04 0.04 {_object_qpos(spec)}"
         ctrl="{home} 0.04 0.04" mpos="{_mocap_pos(spec.human)}"
         mquat="{_mocap_quat()}"/>
  </keyframe>
</mujoco>
"""


def _object_qpos(spec: SceneSpec) -> str:
    parts: list[str] = []
    for o in spec.objects:
        q = np.array([math.cos(o.yaw / 2), 0.0, 0.0, math.sin(o.yaw / 2)])
        parts.append(_f([o.x, o.y, TABLE_TOP_Z + 0.0005, *q]))
        if o.water and o.kind.shape == "vessel":
            for p in water_positions(o):
                parts.append(_f([*p, 1.0, 0.0, 0.0, 0.0]))
    return " ".join(parts)


def _mocap_pos(h: HumanSpec) -> str:
    sx, sy, sz = h.x, h.y + h.shoulder_half_width, h.shoulder_z
    return _f([sx, sy, sz, sx, sy, sz - h.upper_arm_m])


def _mocap_quat() -> str:
    # z axes pointing down: rotation of pi about x
    return "0 1 0 0 0 1 0 0"
