"""UR3e kinematics from its published DH parameters: forward kinematics and closed-form IK.

Frames: the robot base frame (= the simulation world frame). ``T_base_flange`` is the tool
flange; ``T_base_tool`` the gripper's tool centre point (TCP), ``TCP_OFFSET_M`` along the
flange z axis. Joint angles in radians, in the order base, shoulder, elbow, wrist 1-3.

The inverse kinematics is the standard closed form for the UR family (Hawkins, "Analytic
inverse kinematics for the Universal Robots UR-5/UR-10 arms", 2013): up to eight
solutions. ``ur-analytic-ik`` solves the same problem in C++ but prints a line to stdout
for every filtered solution and misses the exact home pose, so it is only used as a test
oracle.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nmm_hri.messages import Floats

# Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR3e).
DH_D = (0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921)
DH_A = (0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0)
DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
# Link masses (kg) and centres of mass in the DH frame of each link, from the same page.
LINK_MASSES_KG = (1.98, 3.4445, 1.437, 0.871, 0.805, 0.261)
LINK_COMS_M = (
    (0.0, -0.02, 0.0),
    (0.13, 0.0, 0.1157),
    (0.05, 0.0, 0.0238),
    (0.0, 0.0, 0.01),
    (0.0, 0.0, 0.01),
    (0.0, 0.0, -0.02),
)
# UR3e technical specification: every joint +-360 degrees; base, shoulder, elbow 180 deg/s,
# wrists 360 deg/s. Torques: UR3/UR3e joint sizes (56 Nm, 56 Nm, 28 Nm, 12 Nm x 3).
JOINT_LIMIT_RAD = 2.0 * math.pi
JOINT_MAX_SPEED_RAD_S = (math.pi, math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi)
JOINT_MAX_TORQUE_NM = (56.0, 56.0, 28.0, 12.0, 12.0, 12.0)

# Home: the arm faces +x (towards the table and the user), tool pointing down with its
# TCP at (0.206, 0.131, 0.317), above every object on the table.
Q_HOME = tuple(math.radians(v) for v in (180.0, -100.0, 60.0, -50.0, -90.0, 0.0))

TCP_OFFSET_M = 0.12  # flange to the grasp centre between the finger pads (see sim/scene.py)

# Solutions closer than this to the wrist singularity (|sin q5| small) are refused.
WRIST_SINGULARITY_SIN = 0.12

Mat4 = npt.NDArray[np.float64]


def dh_transform(theta: float, d: float, a: float, alpha: float) -> Mat4:
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


_DH_CONST = np.array([dh_transform(0.0, DH_D[i], DH_A[i], DH_ALPHA[i]) for i in range(6)])


def fk_flange(q: Floats) -> Mat4:
    """T_base_flange (4x4) for joint angles q (6,): prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""
    qa = np.asarray(q, dtype=float)[:6]
    c, s = np.cos(qa), np.sin(qa)
    A = _DH_CONST.copy()  # (6, 4, 4): Rz(q_i) applied to the constant part's rows 0 and 1
    A[:, 0, :] = c[:, None] * _DH_CONST[:, 0, :] - s[:, None] * _DH_CONST[:, 1, :]
    A[:, 1, :] = s[:, None] * _DH_CONST[:, 0, :] + c[:, None] * _DH_CONST[:, 1, :]
    T: Mat4 = A[0] @ A[1] @ A[2] @ A[3] @ A[4] @ A[5]
    return T


def tcp_transform(offset_m: float = TCP_OFFSET_M) -> Mat4:
    T = np.eye(4)
    T[2, 3] = offset_m
    return T


def fk_tool(q: Floats, tcp_offset_m: float = TCP_OFFSET_M) -> Mat4:
    """T_base_tool (4x4): the flange pose moved by the TCP offset along its z axis."""
    T = fk_flange(q)
    T[:3, 3] += tcp_offset_m * T[:3, 2]
    return T


def _inv(T: Mat4) -> Mat4:
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def ik_flange(T_base_flange: Mat4) -> list[npt.NDArray[np.float64]]:
    """All closed-form solutions (each (6,), angles in (-pi, pi]) reaching T_base_flange."""
    return list(ik_flange_array(T_base_flange))


def ik_flange_array(T_base_flange: Mat4) -> npt.NDArray[np.float64]:
    """All closed-form solutions as an (n, 6) array, angles in (-pi, pi] (n <= 8).

    Scalar closed form (Hawkins 2013) written out so one call costs ~50 us in Python: the
    wrist-1 frame T14 = T01^-1 T T56^-1 T45^-1 is expanded by hand (alpha1 = pi/2,
    alpha5 = -pi/2, alpha6 = 0)."""
    T = T_base_flange
    d1, _, _, d4, d5, d6 = DH_D
    a2, a3 = DH_A[1], DH_A[2]
    r00, r01, r02, px = float(T[0, 0]), float(T[0, 1]), float(T[0, 2]), float(T[0, 3])
    r10, r11, r12, py = float(T[1, 0]), float(T[1, 1]), float(T[1, 2]), float(T[1, 3])
    r20, r21, r22, pz = float(T[2, 0]), float(T[2, 1]), float(T[2, 2]), float(T[2, 3])
    p5x, p5y = px - d6 * r02, py - d6 * r12
    r = math.hypot(p5x, p5y)
    if r < d4 - 1e-9:
        return np.empty((0, 6))
    phi = math.atan2(p5y, p5x)
    asin_term = math.asin(min(1.0, d4 / r))
    out: list[tuple[float, ...]] = []
    two_pi = 2.0 * math.pi
    for q1 in (phi + asin_term, phi + math.pi - asin_term):
        s1, c1 = math.sin(q1), math.cos(q1)
        c5 = r02 * s1 - r12 * c1
        c5 = -1.0 if c5 < -1.0 else (1.0 if c5 > 1.0 else c5)
        acos5 = math.acos(c5)
        # T01^-1 T: rows (c1, s1, 0 | 0), (0, 0, 1 | -d1), (s1, -c1, 0 | 0)
        a00, a01, a02 = c1 * r00 + s1 * r10, c1 * r01 + s1 * r11, c1 * r02 + s1 * r12
        a03 = c1 * px + s1 * py
        a10, a11, a12, a13 = r20, r21, r22, pz - d1
        for sign5 in (1.0, -1.0):
            q5 = sign5 * acos5
            s5 = math.sin(q5)
            if abs(s5) < 1e-9:
                q6 = 0.0  # wrist singular: q6 is free (such solutions are refused later)
            else:
                q6 = math.atan2((-r01 * s1 + r11 * c1) / s5, (r00 * s1 - r10 * c1) / s5)
            s6, c6 = math.sin(q6), math.cos(q6)
            # M = (T45 T56)^-1 as rows; T14 = A M for the first two rows (x, y of frame 4)
            # T45 T56 = [[c5c6, -c5s6, -s5, -s5 d6], [s5c6, -s5s6, c5, c5 d6],
            #            [-s6, -c6, 0, d5], [0, 0, 0, 1]]
            m00, m01, m02 = c5 * c6, s5 * c6, -s6
            m10, m11, m12 = -c5 * s6, -s5 * s6, -c6
            # translation of the inverse: -R^T p with p = (-s5 d6, c5 d6, d5)
            t0 = -(m00 * (-s5 * d6) + m01 * (c5 * d6) + m02 * d5)
            t1 = -(m10 * (-s5 * d6) + m11 * (c5 * d6) + m12 * d5)
            t2 = -(-s5 * (-s5 * d6) + c5 * (c5 * d6))
            # column 0 of T14 and its translation (rows 0, 1)
            b00 = a00 * m00 + a01 * m10 + a02 * (-s5)
            b10 = a10 * m00 + a11 * m10 + a12 * (-s5)
            tx = a00 * t0 + a01 * t1 + a02 * t2 + a03
            ty = a10 * t0 + a11 * t1 + a12 * t2 + a13
            c3 = (tx * tx + ty * ty - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            if abs(c3) > 1.0 + 1e-9:
                continue
            c3 = -1.0 if c3 < -1.0 else (1.0 if c3 > 1.0 else c3)
            acos3 = math.acos(c3)
            q234 = math.atan2(b10, b00)
            base = math.atan2(ty, tx)
            for sign3 in (1.0, -1.0):
                q3 = sign3 * acos3
                q2 = base - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                q4 = q234 - q2 - q3
                out.append(tuple((v + math.pi) % two_pi - math.pi
                                 for v in (q1, q2, q3, q4, q5, q6)))
    return np.array(out, dtype=float).reshape(-1, 6)


@dataclass(frozen=True)
class IKResult:
    q: npt.NDArray[np.float64] | None
    reason: str = ""


def nearest_solution(
    solutions: Sequence[npt.NDArray[np.float64]] | npt.NDArray[np.float64],
    q_ref: Floats,
    *,
    limit_rad: float = JOINT_LIMIT_RAD,
    singularity_sin: float = WRIST_SINGULARITY_SIN,
    weights: Sequence[float] = (1.5, 1.5, 1.0, 0.7, 0.7, 0.4),
) -> IKResult:
    """The solution nearest q_ref (each joint unwrapped by 2 pi within its limits).

    Refuses solutions near the wrist singularity (|sin q5| < singularity_sin).
    (Plain Python floats: for eight 6-vectors this is several times faster than numpy.)
    """
    ref = [float(v) for v in q_ref]
    w = [float(v) for v in weights]
    two_pi = 2.0 * math.pi
    best: list[float] | None = None
    best_cost = math.inf
    singular = False
    n = 0
    for sol in solutions:
        n += 1
        if abs(math.sin(float(sol[4]))) < singularity_sin:
            singular = True
            continue
        q: list[float] = []
        cost = 0.0
        for j in range(6):
            v = float(sol[j])
            cand = v + two_pi * round((ref[j] - v) / two_pi)
            if cand > limit_rad:
                cand -= two_pi
            if cand < -limit_rad:
                cand += two_pi
            if abs(cand) > limit_rad + 1e-9:
                break
            q.append(cand)
            cost += w[j] * abs(cand - ref[j])
            if cost >= best_cost:
                break
        else:
            best, best_cost = q, cost
    if best is None:
        if singular and n:
            return IKResult(None, "the pose is at the wrist singularity")
        if not n:
            return IKResult(None, "the pose is out of the arm's reach")
        return IKResult(None, "no solution within the joint limits")
    return IKResult(np.array(best))


def arm_configuration(q: Floats) -> tuple[bool, bool, bool]:
    """The arm's configuration as (shoulder, wrist, elbow) flags, the three choices that
    separate the closed-form IK solutions: which side of the base the shoulder offset
    swings to, the sign of q5 and the sign of q3."""
    T = fk_flange(q)
    p5 = T[:3, 3] - DH_D[5] * T[:3, 2]
    phi = math.atan2(float(p5[1]), float(p5[0]))
    return (math.cos(float(q[0]) - phi) > 0.0, float(q[4]) > 0.0, float(q[2]) > 0.0)


def ik_tool(
    T_base_tool: Mat4,
    q_ref: Floats,
    tcp_offset_m: float = TCP_OFFSET_M,
    keep_configuration: bool = False,
) -> IKResult:
    """IK for a TCP pose: the admissible solution nearest q_ref. keep_configuration (for
    joint moves) first looks among the solutions in q_ref's own configuration: the nearest
    in joint space may be another configuration that swings the elbow low or the wrist over
    on the way; the nearest of all only if q_ref's configuration cannot reach."""
    T_flange = np.array(T_base_tool, dtype=float)
    T_flange[:3, 3] -= tcp_offset_m * T_flange[:3, 2]
    solutions = ik_flange_array(T_flange)
    if keep_configuration and len(solutions):
        own = arm_configuration(q_ref)
        same = [sol for sol in solutions if arm_configuration(sol) == own]
        res = nearest_solution(same, q_ref)
        if res.q is not None:
            return res
    return nearest_solution(solutions, q_ref)


# --------------------------------------------------------------------- pose helpers


def rot_z(angle: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(angle: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def pose(R: npt.ArrayLike, p: Sequence[float]) -> Mat4:
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(p, dtype=float)
    return T


def top_down_rotation(yaw: float) -> npt.NDArray[np.float64]:
    """Tool z pointing down; tool x along (cos yaw, sin yaw, 0); fingers close along tool y."""
    return rot_z(yaw) @ rot_x(math.pi)


def top_down_pose(p: Sequence[float], yaw: float | None = None) -> Mat4:
    """A top-down TCP pose at p. By default tool x points radially out from the base, so the
    fingers close tangentially and a tilt about the fingers' axis never nears the wrist
    singularity."""
    if yaw is None:
        yaw = math.atan2(p[1], p[0])
    return pose(top_down_rotation(yaw), p)


def rotation_angle(R1: npt.NDArray[np.float64], R2: npt.NDArray[np.float64]) -> float:
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return math.acos(float(np.clip(c, -1.0, 1.0)))


def slerp_rotation(R1: npt.NDArray[np.float64], R2: npt.NDArray[np.float64],
                   s: float) -> npt.NDArray[np.float64]:
    """Rotation a fraction s of the way from R1 to R2 (about the fixed relative axis)."""
    angle = rotation_angle(R1, R2)
    if angle < 1e-6:  # acos is only good to ~1e-8 near 1: below this the axis is noise
        return R1.copy()
    return R1 @ axis_angle(_relative_axis(R1, R2, angle), s * angle)


def _relative_axis(R1: npt.NDArray[np.float64], R2: npt.NDArray[np.float64],
                   angle: float) -> npt.NDArray[np.float64]:
    """The axis of R1^T R2, whose angle (> 0) is given."""
    R = R1.T @ R2
    if math.pi - angle < 1e-6:  # near a half turn: from the symmetric part
        w, v = np.linalg.eigh((R + R.T) / 2.0)
        axis: npt.NDArray[np.float64] = v[:, int(np.argmax(w))]
        return axis
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    axis /= 2.0 * math.sin(angle)
    return axis


def axis_angle(axis: npt.ArrayLike, angle: float) -> npt.NDArray[np.float64]:
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R: npt.NDArray[np.float64] = np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (
        K @ K)
    return R


# ------------------------------------------------------------- straight tool paths
# one interpolation and one IK walk for a straight (movel) path, shared by the simulated
# robot, the verifier's checks and the skill planner, so all three see the same joints

CART_STEP_M = 0.005
CART_STEP_RAD = math.radians(1.5)
MAX_JOINT_JUMP_RAD = 0.35  # between two 5 mm waypoints: more means a branch flip/singularity


def iter_cartesian_waypoints(T_start: Mat4, poses: Sequence[Mat4]) -> Iterator[Mat4]:
    """The dense poses after T_start along straight segments T_start -> poses[0] -> ...,
    made one at a time (a caller can stop at its first failing waypoint). Each segment's
    rotation axis is found once: the same arithmetic as slerp_rotation, so the same bits."""
    prev = np.asarray(T_start, dtype=float)
    eye3 = np.eye(3)
    for T_pose in poses:
        T = np.asarray(T_pose, dtype=float)
        R1 = prev[:3, :3]
        dist = float(np.linalg.norm(T[:3, 3] - prev[:3, 3]))
        ang = rotation_angle(R1, T[:3, :3])
        n = max(1, math.ceil(max(dist / CART_STEP_M, ang / CART_STEP_RAD)))
        K: npt.NDArray[np.float64] | None = None
        KK: npt.NDArray[np.float64] | None = None
        if ang >= 1e-6:  # below this slerp_rotation keeps R1 (the axis is noise)
            u = _relative_axis(R1, T[:3, :3], ang)
            u = u / np.linalg.norm(u)
            K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
            KK = K @ K
        for k in range(1, n + 1):
            s = k / n
            W = np.eye(4)
            W[:3, 3] = (1 - s) * prev[:3, 3] + s * T[:3, 3]
            if K is None or KK is None:
                W[:3, :3] = R1
            else:
                a = s * ang  # R1 @ axis_angle(axis, a), as slerp_rotation takes it
                W[:3, :3] = R1 @ (eye3 + math.sin(a) * K + (1.0 - math.cos(a)) * KK)
            yield W
        prev = T


def cartesian_waypoints(T_start: Mat4, poses: Sequence[Mat4]) -> list[Mat4]:
    """Dense poses along straight segments T_start -> poses[0] -> poses[1] ..."""
    return [np.asarray(T_start, dtype=float), *iter_cartesian_waypoints(T_start, poses)]


def solve_waypoints(waypoints: Sequence[Mat4], q_start: Floats
                    ) -> tuple[npt.NDArray[np.float64] | None, str]:
    """Joint solutions along dense waypoints, each nearest the previous. (N, 6) or a reason."""
    qs = [np.asarray(q_start, dtype=float)]
    for i, W in enumerate(waypoints[1:], start=1):
        res = ik_tool(W, qs[-1])
        if res.q is None:
            p = W[:3, 3]
            return None, (f"no arm configuration reaches ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m: "
                          f"{res.reason}")
        jump = float(np.max(np.abs(res.q - qs[-1])))
        if jump > MAX_JOINT_JUMP_RAD and i > 0:
            p = W[:3, 3]
            return None, (f"the straight path passes too near a singularity at ({p[0]:.2f}, "
                          f"{p[1]:.2f}, {p[2]:.2f}) m (a joint would jump {math.degrees(jump):.0f}"
                          " degrees)")
        qs.append(res.q)
    return np.array(qs, dtype=float), ""
