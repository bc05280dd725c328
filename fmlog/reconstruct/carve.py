"""Space the observations prove free: voxels in front of every camera's measured depth, and the robot's own volume.

Works on the reconstruction grid's voxel centres (P = X * Y * Z, flat, x slowest). A voxel is free
along a view when its corners and centre all lie in front of the depth measured at the pixels they
project to. Pixels with no return (+inf) are empty all along their ray; NaN / <= 0 pixels prove nothing.
"""

from __future__ import annotations

import functools
import numpy as np

from fmlog.reconstruct.views import ObservedView


@functools.lru_cache(maxsize=8)
def voxel_centres(origin_m: tuple, voxel_m: float, shape: tuple) -> np.ndarray:
    """(X * Y * Z, 3) float64 [m] voxel centres, x slowest (read-only, cached per grid)."""
    axes = [origin_m[i] + (np.arange(n) + 0.5) * voxel_m for i, n in enumerate(shape)]
    out = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    out.setflags(write=False)
    return out


_CORNERS = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)] + [[0.0, 0.0, 0.0]])


def free_along_view(view: ObservedView, centres_m: np.ndarray, voxel_m: float, margin_m: float = 0.005) -> np.ndarray:
    """(P,) bool: voxels whose 8 corners and centre all project into the image and lie more than
    margin_m in front of the depth measured at their own pixel (so a voxel that a seen surface
    passes through, or that straddles an object's silhouette, is not carved)."""
    depth = view.depth_m.astype(np.float32, copy=True)
    depth[~(depth > 0)] = 0.0  # NaN and <= 0 carve nothing; +inf (no return) carves the whole ray
    H, W = depth.shape
    free = np.ones(len(centres_m), dtype=bool)
    for offset in _CORNERS:
        u, v, z = view.project(centres_m + offset * voxel_m)
        inside = (z > 0.0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
        free &= inside
        idx = np.flatnonzero(free)
        free[idx] = z[idx] + margin_m < depth[v[idx], u[idx]]
    return free


def robot_shadow(view: ObservedView, centres_m: np.ndarray, depth_m: float, margin_m: float = 0.005) -> np.ndarray:
    """(P,) bool: voxels the robot hides from this view, up to depth_m behind it: their centre projects
    onto a pixel whose return is not an obstacle point (the robot, which the self-filter removed) and
    lies between margin_m and depth_m behind that return. The view says nothing about that space."""
    H, W = view.depth_m.shape
    depth = view.depth_m.astype(np.float32, copy=True)
    robot = np.isfinite(depth) & (depth > 0) & (view.obstacle_depth() == 0.0)  # a return, and no obstacle point
    u, v, z = view.project(centres_m)
    inside = (z > 0.0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    out = np.zeros(len(centres_m), dtype=bool)
    idx = np.flatnonzero(inside)
    idx = idx[robot[v[idx], u[idx]]]
    behind = z[idx] - depth[v[idx], u[idx]]
    out[idx] = (behind > margin_m) & (behind <= depth_m)
    return out


def robot_volume(spheres: np.ndarray, clearance_m: float, origin_m, voxel_m: float, shape) -> np.ndarray:
    """(X, Y, Z) bool: voxels whose centre lies within radius + clearance_m of any sphere (K, 4) [m] (xyz, radius).

    All spheres at once: each tests the voxels of a window as wide as the largest sphere's bounding
    box of voxels, starting at its own box (voxels past its box are farther than its radius)."""
    out = np.zeros(shape, dtype=bool)
    spheres = np.asarray(spheres, dtype=np.float64).reshape(-1, 4)
    if not len(spheres):
        return out
    origin, dims = np.asarray(origin_m, dtype=np.float64), np.asarray(shape)
    c, r = spheres[:, :3], spheres[:, 3] + clearance_m  # (K, 3), (K,)
    lo = np.clip(np.floor((c - r[:, None] - origin) / voxel_m).astype(int), 0, dims)
    hi = np.clip(np.ceil((c + r[:, None] - origin) / voxel_m).astype(int) + 1, 0, dims)
    width = int((hi - lo).max())
    if width <= 0:
        return out
    j = lo[:, :, None] + np.arange(width)  # (K, 3, W) voxel indices per axis
    ok = j < hi[:, :, None]
    ax = origin[None, :, None] + (j + 0.5) * voxel_m - c[:, :, None]  # (K, 3, W) [m] centre - sphere, per axis
    d2 = ax[:, 0, :, None, None] ** 2 + ax[:, 1, None, :, None] ** 2 + ax[:, 2, None, None, :] ** 2  # (K, W, W, W)
    hit = (d2 <= (r * r)[:, None, None, None]) & ok[:, 0, :, None, None] & ok[:, 1, None, :, None] & ok[:, 2, None, None, :]
    k, a, b, e = np.nonzero(hit)
    out[j[k, 0, a], j[k, 1, b], j[k, 2, e]] = True
    return out
