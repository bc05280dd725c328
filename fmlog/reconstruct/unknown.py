"""The space no camera saw, on a coarse grid: never-seen voxels and those the robot's silhouette hid.

Part of `reconstruct` (its `unknown_space` option): a voxel of the coarse grid (the reconstruction
grid's, `unknown_stride` times coarser) is *seen* when some view's ray through its centre proves it
free (the centre lies in front of the depth measured at its pixel, or that pixel has no return), or
when the robot's own volume at a known configuration covers its centre. Every other voxel is
*unknown*: behind observed surfaces, outside every image, or *hidden* behind the robot (its centre
projects onto a pixel whose return is the robot's and lies behind that return, `carve.robot_shadow`).
The result is two signed distance grids [m] (negative inside), read by the optimizer's soft
"unknown" cost through `fmlog.field.UnknownSpace`.
"""

from __future__ import annotations

import numpy as np

from fmlog.field import UnknownSpace
from fmlog.reconstruct.carve import robot_shadow, robot_volume, voxel_centres
from fmlog.reconstruct.voxels import edt_sdf

_FAR_M = 100.0  # "hidden" reaches this far behind the robot: all of its shadow
_UNKNOWN_FREE_M = 1.0  # distance reported where no voxel is unknown


def seen_free(view, centres_m: np.ndarray, margin_m: float = 0.005) -> np.ndarray:
    """(P,) bool: voxel centres (P, 3) [m] in the image, in front of the camera and more than margin_m
    in front of the depth measured at their pixel (a pixel without a return, +inf, frees its whole ray)."""
    depth = view.depth_m.astype(np.float32, copy=True)
    depth[~(depth > 0)] = 0.0  # NaN / <= 0 prove nothing
    H, W = depth.shape
    u, v, z = view.project(centres_m)
    out = (z > 0.0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    idx = np.flatnonzero(out)
    out[idx] = z[idx] + margin_m < depth[v[idx], u[idx]]
    return out


def coarse_grid(origin_m, voxel_m: float, shape, stride: int) -> tuple[tuple, float, tuple]:
    """(origin_m, voxel_m, shape) of the grid `stride` times coarser than (origin_m, voxel_m, shape), same corner."""
    return tuple(float(o) for o in origin_m), voxel_m * stride, tuple(-(-int(n) // stride) for n in shape)


def unknown_masks(views, robot_spheres: np.ndarray | None, origin_m, voxel_m: float, shape,
                  robot_clearance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(unknown, hidden) (X, Y, Z) bool on the grid (origin_m, voxel_m, shape): voxels no view proves
    free and the robot (spheres (K, 4) [m], grown by robot_clearance_m) does not occupy; and those of
    them behind the robot's silhouette in some view."""
    centres = voxel_centres(tuple(origin_m), voxel_m, tuple(shape))
    seen = np.zeros(len(centres), dtype=bool)
    for v in views:
        seen |= seen_free(v, centres)
    unknown = ~seen
    if robot_spheres is not None and len(robot_spheres):
        unknown &= ~robot_volume(robot_spheres, robot_clearance_m, origin_m, voxel_m, shape).reshape(-1)
    hidden = np.zeros(len(centres), dtype=bool)
    idx = np.flatnonzero(unknown)
    for v in views:
        hidden[idx] |= robot_shadow(v, centres[idx], _FAR_M)
    return unknown.reshape(shape), hidden.reshape(shape)


def unknown_space(views, robot_spheres, config) -> UnknownSpace:
    """The `UnknownSpace` of the views on config's grid made `config.unknown_stride` times coarser."""
    origin, voxel, shape = coarse_grid(config.origin_m, config.voxel_m, config.shape, config.unknown_stride)
    # The robot's volume is freed half a coarse voxel wider, so that its spheres at start and goal lie
    # clear of the never-seen space as the coarse field's surface (half a voxel beyond its centres) draws it.
    unknown, hidden = unknown_masks(views, robot_spheres, origin, voxel, shape, config.robot_clearance_m + 0.5 * voxel)
    return UnknownSpace.from_arrays(origin, voxel, edt_sdf(unknown, voxel, _UNKNOWN_FREE_M),
                                    edt_sdf(hidden, voxel, _UNKNOWN_FREE_M))
