"""Pinhole camera geometry for the renderer: poses, intrinsics and pybullet's OpenGL matrices.

Conventions: `T_base_cam` is OpenCV (x right, y down, z forward along the optical axis); pixel
(u, v) = (column, row), row 0 at the top. pybullet's TinyRenderer samples image pixel (u, v) at
OpenGL window coordinates (u, H - 1 - v), without the usual half-pixel offset, so the principal
point is cx = W/2, cy = H/2 - 1 (measured: a tilted plane back-projects within 0.04 mm with these,
against 35 mm with the textbook W/2 - 0.5 at 3 m and 80x60 pixels). OpenGL's
camera frame (x right, y up, z backward) is T_cv_gl = diag(1, -1, -1).
"""

from __future__ import annotations

import math

import numpy as np

_CV_FROM_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def look_at(eye_m: np.ndarray, target_m: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_base_cam (4, 4), OpenCV convention, of a camera at eye_m (3,) looking at target_m (3,)."""
    eye_m, target_m = np.asarray(eye_m, float), np.asarray(target_m, float)
    z = target_m - eye_m
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-6:  # looking straight along `up`: any right vector works
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye_m
    return T


def intrinsics(width: int, height: int, fov_deg: float) -> np.ndarray:
    """K (3, 3) [px] of TinyRenderer's image for vertical fov `fov_deg`, square pixels (see module doc)."""
    f = 0.5 * height / math.tan(math.radians(fov_deg) / 2)
    return np.array([[f, 0.0, width / 2], [0.0, f, height / 2 - 1.0], [0.0, 0.0, 1.0]])


def gl_view_matrix(T_base_cam: np.ndarray) -> list[float]:
    """pybullet view matrix (16 floats, column-major) = T_gl_base for an OpenCV pose T_base_cam."""
    T_gl_base = np.linalg.inv(T_base_cam @ _CV_FROM_GL)
    return T_gl_base.T.reshape(-1).tolist()


def linearize_depth(buffer: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """OpenGL depth buffer d in [0, 1] (H, W) -> metric depth along the optical axis (H, W) float32 [m].

    z = far * near / (far - (far - near) * d); pixels at the far plane (d >= 1, nothing hit) -> +inf.
    """
    d = np.asarray(buffer, dtype=np.float64)
    z = far_m * near_m / (far_m - (far_m - near_m) * d)
    z[d >= 1.0 - 1e-7] = np.inf
    return z.astype(np.float32)


def sample_eye_target(rng: np.random.Generator, config) -> tuple[np.ndarray, np.ndarray]:
    """One random camera (eye_m (3,), target_m (3,)) within the ranges of a RenderConfig."""
    target = np.asarray(config.target_centre_m) + rng.uniform(-1, 1, 3) * np.asarray(config.target_jitter_m)
    dist = rng.uniform(*config.distance_range_m)
    elev = math.radians(rng.uniform(*config.elevation_range_deg))
    azim = math.radians(rng.uniform(*config.azimuth_range_deg))
    offset = dist * np.array([math.cos(elev) * math.cos(azim), math.cos(elev) * math.sin(azim), math.sin(elev)])
    return target + offset, target
