"""The UR3e's shape: its link radii and the capsules around its links and gripper.

One table for the three that need the arm's outline: the simulator builds its geoms from
the radii (``sim/scene.py``), the verifier keeps the arm clear of objects along these
capsules (``motion/skills.py``), and the camera's self filter removes the depth points
inside them (``perception/self_filter.py``). The sizes are the published UR3e outline.
"""

from __future__ import annotations

from nmm_hri.robot.kinematics import DH_A, DH_D

# the radius of each link's body, base link first (a joint housing is HOUSING_SCALE wider)
LINK_RADII_M: tuple[float, ...] = (0.06, 0.054, 0.045, 0.040, 0.040, 0.032)
HOUSING_SCALE = 1.05

Point = tuple[float, float, float]
# (frame index, p0, p1, radius_m). Frame k < 6 is the frame of link k after its own
# joint's rotation: prod_{j<k} DH_j(q_j) @ Rz(q_k); frame 6 is the tool flange; -1 is
# the base.
Capsule = tuple[int, Point, Point, float]
_D1, _D4, _D5, _D6 = DH_D[0], DH_D[3], DH_D[4], DH_D[5]
_A2, _A3 = DH_A[1], DH_A[2]
_R = LINK_RADII_M
UR3E_LINK_CAPSULES: tuple[Capsule, ...] = (
    (-1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.05), 0.064),  # base
    (0, (0.0, 0.0, _D1 - 0.05), (0.0, 0.0, _D1 + 0.04), _R[0]),  # shoulder
    (1, (0.0, 0.0, 0.07), (0.0, 0.0, 0.17), _R[1] * HOUSING_SCALE),  # shoulder joint housing
    (1, (0.0, 0.0, 0.12), (_A2 * 0.97, 0.0, 0.12), _R[1]),  # upper arm
    (2, (0.0, 0.0, -0.015), (0.0, 0.0, 0.075), _R[2] * HOUSING_SCALE),  # elbow housing
    (2, (0.0, 0.0, 0.03), (_A3 * 0.97, 0.0, 0.03), _R[2]),  # forearm
    (3, (0.0, 0.0, _D4 - 0.07), (0.0, 0.0, _D4 + 0.01), _R[3]),  # wrist 1
    (4, (0.0, 0.0, _D5 - 0.065), (0.0, 0.0, _D5 + 0.015), _R[4]),  # wrist 2
    (5, (0.0, 0.0, _D6 - 0.04), (0.0, 0.0, _D6), _R[5]),  # wrist 3
    (6, (0.0, 0.0, 0.0), (0.0, 0.0, 0.015), 0.037),  # coupling
    (6, (0.0, -0.055, 0.045), (0.0, 0.055, 0.045), 0.032),  # palm
    (6, (0.0, -0.05, 0.10), (0.0, 0.05, 0.10), 0.03),  # fingers (fully open)
)
