"""Depth back-projection and robot self-filtering (numpy, vectorized).

Back-projection uses the pinhole model of `K` with depth along the optical axis (OpenCV camera:
x right, y down, z forward); self-filtering marks points inside the UR5e capsules posed at q.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot import load_ur5e


def backproject(depth_m: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Valid pixels -> base-frame points.

    depth_m (H, W) [m] (non-finite or <= 0 = no return); K (3, 3) [px]; T_base_cam (4, 4).
    Returns xyz_m (M, 3) float64 [m] and the flat pixel indices (M,) int64 they came from.
    """
    H, W = depth_m.shape
    flat = np.flatnonzero(np.isfinite(depth_m) & (depth_m > 0))
    z = depth_m.reshape(-1)[flat].astype(np.float64)
    v, u = np.divmod(flat, W)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    p_cam = np.stack([x, y, z], axis=1)  # (M, 3)
    return p_cam @ T_base_cam[:3, :3].T + T_base_cam[:3, 3], flat


def posed_capsules(q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UR5e capsules at q_rad (6,): p0_m (C, 3), p1_m (C, 3) in the base frame, radius_m (C,)."""
    robot = load_ur5e()
    T = robot.link_poses(np.asarray(q_rad, dtype=np.float64))  # (7, 4, 4)
    caps = robot.capsules
    link = np.array([c.link for c in caps])
    R, t = T[link, :3, :3], T[link, :3, 3]  # (C, 3, 3), (C, 3)
    p0 = np.einsum("cij,cj->ci", R, np.array([c.p0_m for c in caps])) + t
    p1 = np.einsum("cij,cj->ci", R, np.array([c.p1_m for c in caps])) + t
    return p0, p1, np.array([c.radius_m for c in caps])


def capsule_clearance(xyz_m: np.ndarray, p0_m: np.ndarray, p1_m: np.ndarray, radius_m: np.ndarray,
                      max_distance_m: float = np.inf) -> np.ndarray:
    """Signed distance of points (M, 3) to the union of C capsules -> (M,) [m] (negative inside).

    Exact where the result is <= max_distance_m; points farther than that from every capsule's
    bounding box (a cheap pre-filter) get +inf.
    """
    out = np.full(len(xyz_m), np.inf)
    pad = radius_m[:, None] + max_distance_m  # (C, 1)
    lo, hi = np.minimum(p0_m, p1_m) - pad, np.maximum(p0_m, p1_m) + pad  # (C, 3) capsule boxes
    cand = np.flatnonzero(np.all((xyz_m >= lo.min(0)) & (xyz_m <= hi.max(0)), axis=1))  # inside the arm's box
    pts = xyz_m[cand]
    for a, b, r, l, h in zip(p0_m, p1_m, radius_m, lo, hi):  # C ~ 10 capsules, vectorized over points
        sel = np.flatnonzero(np.all((pts >= l) & (pts <= h), axis=1))
        if len(sel) == 0:
            continue
        near = cand[sel]
        ab = b - a
        denom = float(ab @ ab)
        ap = pts[sel] - a
        t = np.clip(ap @ ab / denom, 0.0, 1.0) if denom > 1e-12 else np.zeros(len(near))
        d = np.linalg.norm(ap - t[:, None] * ab, axis=1) - r
        out[near] = np.minimum(out[near], d)
    return out
