"""The reconstruct verb for obstacle points alone (no depth image): occupancy, mesh and `VoxelSdf`.

Beside `reconstruct` (depth images, whose rays also prove space free): a cloud that did not come
from one known camera says only where obstacle surfaces are. Each obstacle point occupies its voxel;
with the sensor's origin `eye_m` known, the band of `ReconstructConfig.band_m` behind each point
(away from the sensor) is occupied too, as `reconstruct` does before carving. The robot's volume
at the configurations it is known to occupy (start and goal) is free by definition.
"""

from __future__ import annotations

import time

import numpy as np
import trimesh

from fmlog.errors import PerceptionError
from fmlog.field import FREE_DISTANCE_M, VoxelSdf
from fmlog.reconstruct.carve import robot_volume
from fmlog.reconstruct.config import ReconstructConfig
from fmlog.reconstruct.reconstruct import ReconstructResult
from fmlog.reconstruct.voxels import edt_sdf, extrude_occupancy, surface_mesh


def point_occupancy(xyz_m: np.ndarray, config: ReconstructConfig) -> np.ndarray:
    """(X, Y, Z) bool: the voxels of the config's grid holding at least one point of xyz_m (M, 3) [m]."""
    occ = np.zeros(config.shape, dtype=bool)
    ijk = np.floor((np.asarray(xyz_m, dtype=np.float64) - np.asarray(config.origin_m)) / config.voxel_m).astype(np.int64)
    ijk = ijk[np.all((ijk >= 0) & (ijk < np.asarray(config.shape)), axis=1)]
    occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    return occ


def reconstruct_points(obstacle_xyz_m, config: ReconstructConfig, robot_q_rad=None, eye_m=None) -> ReconstructResult:
    """Reconstruct obstacles from their surface points.

    obstacle_xyz_m (M, 3) [m] base frame (non-finite rows ignored); robot_q_rad (F, 6) [rad] or
    None: configurations whose robot volume (spheres + `robot_clearance_m`) is cleared; eye_m (3,)
    [m] or None: the sensor origin, which adds the `band_m` band behind each point. The mesh is the
    occupancy's voxel surface (there is no depth image to integrate).
    """
    t0 = time.perf_counter()
    xyz = np.asarray(obstacle_xyz_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise PerceptionError(f"reconstruct(points): obstacle_xyz_m shape {xyz.shape}: expected (M, 3) [m]")
    xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    if len(xyz) < config.min_points:
        raise PerceptionError(f"reconstruct(points): {len(xyz)} finite obstacle points; need min_points={config.min_points}")
    lo, hi = np.asarray(config.origin_m), np.asarray(config.upper_m)
    in_grid = int(np.all((xyz >= lo) & (xyz < hi), axis=1).sum())
    occ = point_occupancy(xyz, config)
    if eye_m is not None:
        occ |= extrude_occupancy(xyz, np.asarray(eye_m, dtype=np.float64), config.band_m, config.origin_m,
                                 config.voxel_m, config.shape, config.surface_offset_m)
    band = int(occ.sum())
    t1 = time.perf_counter()
    n_robot = 0
    if robot_q_rad is not None and np.size(robot_q_rad):
        from fmlog.robot import load_ur5e

        spheres = load_ur5e().spheres(np.asarray(robot_q_rad, dtype=np.float64).reshape(-1, 6)).reshape(-1, 4)
        body = robot_volume(spheres, config.robot_clearance_m, config.origin_m, config.voxel_m, config.shape)
        n_robot = int((occ & body).sum())
        occ &= ~body
    t2 = time.perf_counter()
    sdf = edt_sdf(occ, config.voxel_m, FREE_DISTANCE_M)
    t3 = time.perf_counter()
    mesh = trimesh.Trimesh(*surface_mesh(occ, config.origin_m, config.voxel_m), process=False) if occ.any() else trimesh.Trimesh()
    verts = np.asarray(mesh.vertices, dtype=np.float32).reshape(-1, 3)
    tris = np.asarray(mesh.faces, dtype=np.int32).reshape(-1, 3)
    t4 = time.perf_counter()
    return ReconstructResult(occ, mesh, verts, tris, VoxelSdf(np.asarray(config.origin_m), config.voxel_m, sdf), in_grid,
                             0, band, 0, n_robot, 1 if len(tris) else 0, t1 - t0, t2 - t1, t4 - t3, t3 - t2,
                             time.perf_counter() - t0)
