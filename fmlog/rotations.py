"""Rotations of fmlog, the one home of its quaternion helpers. Quaternions are wxyz, unit length.

numpy (scipy's Rotation for matrix -> quaternion), so the scene files, the collision fields and the
recorder's drawings all use the same conversions (a problem file's obstacle and its drawing in the viewers
can never disagree).
"""

from __future__ import annotations

import math

import numpy as np

UNIT_QUATERNION_TOL = 1e-6  # allowed | |q| - 1 | of a quat_wxyz (problem files and collision fields alike)


def is_unit_quaternion(q_wxyz) -> bool:
    """|q| within UNIT_QUATERNION_TOL of 1 (and finite)."""
    n = float(np.linalg.norm(np.asarray(q_wxyz, dtype=np.float64)))
    return bool(np.isfinite(n) and abs(n - 1.0) <= UNIT_QUATERNION_TOL)


def rotation_from_quat_wxyz(q_wxyz) -> np.ndarray:
    """Unit quaternion wxyz (4,) -> rotation matrix R (3, 3) (the one conversion of the project)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=np.float64)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_wxyz_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """The rotation by yaw_rad about +z as a wxyz tuple."""
    return (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions (4,) x (4,)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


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
    """Rotation matrices (..., 3, 3) -> unit quaternions wxyz (..., 4), w >= 0.

    scipy's `Rotation.from_matrix` does the conversion (vectorized: a plan's 128 x 7 link frames in one
    call, what the recorder's robot motion needs); only the order (xyzw -> wxyz) and the sign are ours."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=np.float64)
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=-1)
    wxyz *= np.where(wxyz[:, :1] < 0, -1.0, 1.0)
    return wxyz.reshape(R.shape[:-2] + (4,))
