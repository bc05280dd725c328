"""UR5e constants: DH parameters, limits and the collision capsules, in DH link frames.

Everything the robot package derives (the URDF, the sphere model, fcl shapes) is computed from
the tables in this file, so there is one source of truth for the arm's geometry.

Frames: `F_0` is `base_link` (the DH base convention: z up, joint 1 about z). `F_i` (i = 1..6) is
the standard-DH frame after joint i: T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i). `F_6` is `tool0`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
LINK_NAMES = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
TOOL_FRAME = "tool0"

# Public UR5e DH parameters [m, rad].
DH_D_M = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
DH_A_M = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
DH_ALPHA_RAD = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

# Limits, stated once. Position: +-2pi, elbow +-pi. Derivative limits are per joint, symmetric.
JOINT_LIMITS_RAD = np.array([[-2 * math.pi, 2 * math.pi]] * 6)
JOINT_LIMITS_RAD[2] = [-math.pi, math.pi]
VELOCITY_LIMIT_RAD_S = np.full(6, math.pi)
ACCELERATION_LIMIT_RAD_S2 = np.full(6, 12.0)
JERK_LIMIT_RAD_S3 = np.full(6, 500.0)


@dataclass(frozen=True)
class Capsule:
    """A capsule fixed to DH frame `F_link`: the segment p0_m -> p1_m swept by a ball of radius_m."""

    name: str
    link: int  # index into LINK_NAMES (0 = base_link, i = F_i)
    p0_m: tuple[float, float, float]
    p1_m: tuple[float, float, float]
    radius_m: float


# Sized to the real arm (housing diameters 128/115/90 mm); coordinates in the DH frame F_link.
CAPSULES: tuple[Capsule, ...] = (
    Capsule("base", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.05), 0.075),
    Capsule("shoulder_column", 1, (0.0, -0.0725, 0.0), (0.0, 0.0, 0.0), 0.064),
    Capsule("shoulder_housing", 1, (0.0, 0.0, -0.02), (0.0, 0.0, 0.135), 0.064),
    Capsule("upper_arm", 2, (0.425, 0.0, 0.135), (0.0, 0.0, 0.135), 0.058),
    Capsule("elbow_housing", 2, (0.0, 0.0, 0.0), (0.0, 0.0, 0.135), 0.058),
    Capsule("forearm", 3, (0.3922, 0.0, 0.0), (0.0, 0.0, 0.0), 0.045),
    Capsule("wrist_1_housing", 3, (0.0, 0.0, 0.0), (0.0, 0.0, 0.1333), 0.045),
    Capsule("wrist_1", 4, (0.0, 0.0, -0.02), (0.0, 0.0, 0.0997), 0.045),
    Capsule("wrist_2", 5, (0.0, 0.0, -0.02), (0.0, 0.0, 0.07), 0.045),
    Capsule("wrist_3", 6, (0.0, 0.0, -0.035), (0.0, 0.0, 0.0), 0.040),
)

# Link pairs checked for self-collision: non-adjacent links whose geometry can actually meet.
# (forearm, wrist_2) is left out: their capsules are 9.97 cm apart by construction (d5) at any q.
SELF_COLLISION_PAIRS: tuple[tuple[int, int], ...] = (
    (0, 2), (0, 3), (0, 4), (0, 5), (0, 6),
    (1, 3), (1, 4), (1, 5), (1, 6),
    (2, 4), (2, 5), (2, 6),
    (3, 6),
)

# Links checked against obstacles and the floor. The base is bolted to the table.
OBSTACLE_LINKS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)

# Upper bound of how far the sphere model may stick out of the capsules [m].
SPHERE_MAX_OVERSHOOT_M = 0.02
