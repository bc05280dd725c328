"""Synthetic expert data for the seed tests: the bump's side is only visible in the point cloud.

Each problem: start/goal in a box, an obstacle blob at y = +0.3 or -0.3 (label 0) beside a column
of robot points (label 1); the expert trajectory is the straight line plus a sin-shaped detour
whose sign is the blob's side, so a network must read the cloud to beat linear interpolation.
"""

from __future__ import annotations

import numpy as np
import torch

from fmlog.seed.train import TrainingSet

BUMP_RAD = np.array([0.8, 0.4, 0.0, 0.3, 0.0, 0.0])


def synthetic_problem(rng: np.random.Generator, cams: int = 2, n_points: int = 256):
    """-> (trajectory (T, D), start (D,), goal (D,), clouds (C, N, 4), side in {-1, +1})."""
    start, goal = rng.uniform(-1.0, 1.0, 6), rng.uniform(-1.0, 1.0, 6)
    side = float(rng.choice([-1.0, 1.0]))
    s = np.linspace(0.0, 1.0, 128)[:, None]
    traj = (1 - s) * start + s * goal + side * np.sin(np.pi * s) * BUMP_RAD
    clouds = []
    for _ in range(cams):
        n_obs = int(n_points * 0.7)
        obs = np.array([0.5, 0.3 * side, 0.3]) + rng.normal(0, 0.05, (n_obs, 3))
        rob = np.column_stack([rng.normal(0, 0.03, n_points - n_obs), rng.normal(0, 0.03, n_points - n_obs),
                               rng.uniform(0, 0.8, n_points - n_obs)])
        pts = np.concatenate([np.column_stack([obs, np.zeros(n_obs)]), np.column_stack([rob, np.ones(len(rob))])])
        clouds.append(pts[rng.permutation(n_points)])
    return traj, start, goal, np.stack(clouds), side


def synthetic_set(m: int, seed: int, cams: int = 2, n_points: int = 256) -> TrainingSet:
    rng = np.random.default_rng(seed)
    rows = [synthetic_problem(rng, cams, n_points) for _ in range(m)]
    f = lambda i: torch.as_tensor(np.stack([r[i] for r in rows]), dtype=torch.float32)  # noqa: E731
    return TrainingSet(f(0), f(1), f(2), f(3), torch.zeros(m, dtype=torch.long))


def pillar_problem(rng: np.random.Generator, cams: int = 1, n_points: int = 256, clutter: int = 0):
    """A pillar stands left or right of the straight line; the expert detours on the FREE side.

    -> (trajectory (T, D), start (D,), goal (D,), clouds (C, N, 4), side in {-1, +1} of the pillar).
    Every cloud holds the same kinds of points whatever the side: a table top (obstacle), the robot
    column (robot), `clutter` boxes (obstacle, 10 cm, anywhere beyond |y| = 0.35 m) and one pillar
    (obstacle, 4 cm radius, 60 cm tall) at y = side * U(0.15, 0.25) m; so the side is only in where
    the pillar's points are, and the right detour (-side) only in the cloud.
    """
    start, goal = rng.uniform(-1.0, 1.0, 6), rng.uniform(-1.0, 1.0, 6)
    side = float(rng.choice([-1.0, 1.0]))
    y_pillar = side * rng.uniform(0.15, 0.25)
    s = np.linspace(0.0, 1.0, 128)[:, None]
    traj = (1 - s) * start + s * goal - side * np.sin(np.pi * s) * BUMP_RAD
    clouds = []
    for _ in range(cams):
        n_pillar, n_clutter = n_points // 8, (n_points // 4) if clutter else 0
        n_table = n_points // 2 - n_clutter
        n_robot = n_points - n_table - n_pillar - n_clutter
        table = np.column_stack([rng.uniform(0.2, 0.8, n_table), rng.uniform(-0.5, 0.5, n_table), np.zeros(n_table)])
        a, z = rng.uniform(0, 2 * np.pi, n_pillar), rng.uniform(0.0, 0.6, n_pillar)
        pillar = np.column_stack([0.5 + 0.04 * np.cos(a), y_pillar + 0.04 * np.sin(a), z])
        robot = np.column_stack([rng.normal(0, 0.03, n_robot), rng.normal(0, 0.03, n_robot), rng.uniform(0, 0.8, n_robot)])
        parts = [np.column_stack([table, np.zeros(n_table)]), np.column_stack([pillar, np.zeros(n_pillar)]),
                 np.column_stack([robot, np.ones(n_robot)])]
        if clutter:
            centres = np.column_stack([rng.uniform(0.2, 0.8, clutter), rng.choice([-1, 1], clutter) * rng.uniform(0.35, 0.5, clutter),
                                       rng.uniform(0.05, 0.5, clutter)])
            box = centres[rng.integers(clutter, size=n_clutter)] + rng.uniform(-0.05, 0.05, (n_clutter, 3))
            parts.append(np.column_stack([box, np.zeros(n_clutter)]))
        pts = np.concatenate(parts)
        clouds.append(pts[rng.permutation(n_points)])
    return traj, start, goal, np.stack(clouds), side


def pillar_set(m: int, seed: int, cams: int = 1, n_points: int = 256, clutter: int = 0) -> tuple[TrainingSet, np.ndarray]:
    """m pillar problems -> (TrainingSet, sides (m,) of the pillars)."""
    rng = np.random.default_rng(seed)
    rows = [pillar_problem(rng, cams, n_points, clutter) for _ in range(m)]
    f = lambda i: torch.as_tensor(np.stack([r[i] for r in rows]), dtype=torch.float32)  # noqa: E731
    return TrainingSet(f(0), f(1), f(2), f(3), torch.zeros(m, dtype=torch.long)), np.array([r[4] for r in rows])
