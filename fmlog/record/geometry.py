"""Robot geometry as the recorder draws it: posed capsules (quaternions: `fmlog.rotations`).

Pure numpy (plus `fmlog.robot`); shared by the MCAP and Rerun writers so both show the same robot.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot import load_ur5e


def robot_capsules(q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Capsules of the UR5e at q (6,) [rad] -> (p0_m (C,3), p1_m (C,3), radius_m (C,), names)."""
    robot = load_ur5e()
    T = np.asarray(robot.link_poses(np.asarray(q_rad, dtype=np.float64)))  # (7, 4, 4)
    p0 = np.array([T[c.link, :3, :3] @ c.p0_m + T[c.link, :3, 3] for c in robot.capsules])
    p1 = np.array([T[c.link, :3, :3] @ c.p1_m + T[c.link, :3, 3] for c in robot.capsules])
    r = np.array([c.radius_m for c in robot.capsules])
    return p0, p1, r, [c.name for c in robot.capsules]
