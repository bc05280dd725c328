"""Goals as tool poses: a position in a target region, tool0's z axis along the region's approach.

Part of the scene sampler (`SceneConfig(goal_kind="pose")`). A shelf cell or a window is reached
horizontally, into the unit; a drawer, a bin or the tabletop from above. The roll about the
approach axis is random. Candidate poses of a region are solved in one IK batch
(`fmlog.robot.ik`) with the caller's collision predicate as the filter; the first pose with a free
solution is kept, and the sampler picks one of its solutions at random: that configuration is the
problem's `goal_rad`, the one the expert plans to and the evaluation compares the planner with.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from fmlog.robot.ik import IkConfig, solve_ik
from fmlog.rotations import quat_mul
from fmlog.scene.families import Region
from fmlog.scene.types import CollisionPredicate, ToolPose


def approach_quat_wxyz(approach, roll_rad: float) -> np.ndarray:
    """Unit quaternion (wxyz) of a tool frame whose z axis is `approach` (3,), turned by roll_rad about it."""
    a = np.asarray(approach, dtype=np.float64)
    a = a / np.linalg.norm(a)
    axis = np.cross([0.0, 0.0, 1.0], a)
    s = np.linalg.norm(axis)
    if s < 1e-12:  # already along +z, or exactly opposite (a half turn about x)
        align = np.array([1.0, 0.0, 0.0, 0.0]) if a[2] > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    else:
        angle = math.atan2(s, a[2])
        align = np.concatenate([[math.cos(angle / 2)], axis / s * math.sin(angle / 2)])
    roll = np.array([math.cos(roll_rad / 2), 0.0, 0.0, math.sin(roll_rad / 2)])
    q = quat_mul(align, roll)
    return q / np.linalg.norm(q)


def candidate_poses(region: Region, rng: np.random.Generator, n: int) -> list[ToolPose]:
    """n tool poses: uniform positions in the region, z along its approach, uniform roll."""
    positions = region.sample(rng, n)
    rolls = rng.uniform(-math.pi, math.pi, n)
    return [ToolPose(tuple(float(v) for v in p), tuple(float(v) for v in approach_quat_wxyz(region.approach, r)))
            for p, r in zip(positions, rolls)]


def sample_pose_goal(obstacles, region: Region, rng: np.random.Generator, candidates: int, ik: IkConfig,
                     in_collision: CollisionPredicate) -> tuple[ToolPose, np.ndarray] | None:
    """A reachable free tool pose in `region` and the sampler's pick among its IK solutions (6,) [rad], or None."""
    poses = candidate_poses(region, rng, candidates)
    T = np.stack([p.T_base_tool() for p in poses])  # (P, 4, 4)
    generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
    res = solve_ik(T, ik, generator, is_valid=lambda q: ~np.asarray(in_collision(obstacles, q), dtype=bool))
    solved = np.flatnonzero(res.solved)
    if len(solved) == 0:
        return None
    p = int(solved[0])
    sol = res.solutions(p)
    return poses[p], sol[int(rng.integers(len(sol)))].copy()
