"""Robot and obstacle geometry as the recorder draws it: posed capsules, quaternions.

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


def quat_wxyz_from_z_to(v: np.ndarray) -> np.ndarray:
    """Unit quaternions wxyz rotating +z onto directions v (C, 3) -> (C, 4)."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    d = np.where(n > 1e-12, v / np.maximum(n, 1e-12), [0.0, 0.0, 1.0])
    z = np.array([0.0, 0.0, 1.0])
    q = np.concatenate([1.0 + (d @ z)[..., None], np.cross(z, d)], axis=-1)
    anti = q[..., 0] < 1e-9  # d == -z: rotate pi about x
    q[anti] = [0.0, 1.0, 0.0, 0.0]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_wxyz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion wxyz (4,)."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)

