"""The reconstruct verb: one view's obstacle points -> occupancy, a mesh and a `VoxelSdf`.

Fourth stage of the data flow (segment -> reconstruct -> optimize). The optimizer queries the
resulting `fmlog.field.VoxelSdf` as its collision field.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fmlog.errors import PerceptionError
from fmlog.field import FREE_DISTANCE_M, VoxelSdf
from fmlog.reconstruct.config import ReconstructConfig
from fmlog.reconstruct.voxels import edt_sdf, extrude_occupancy, raycast_sdf, surface_mesh


@dataclass(frozen=True)
class ReconstructResult:
    """occupancy (X, Y, Z) bool; mesh_vertices_m (V, 3) float32 [m]; mesh_triangles (F, 3) int32
    (the closed voxel surface, empty when config.build_mesh is False unless sdf_method needs it);
    sdf: VoxelSdf on the config's grid."""

    occupancy: np.ndarray
    mesh_vertices_m: np.ndarray
    mesh_triangles: np.ndarray
    sdf: VoxelSdf
    num_points_in_grid: int
    occupancy_s: float
    mesh_s: float
    sdf_s: float
    time_s: float

    def summary(self) -> dict[str, float | int | bool | str]:
        return {
            "time_s": self.time_s,
            "occupancy_s": self.occupancy_s,
            "mesh_s": self.mesh_s,
            "sdf_s": self.sdf_s,
            "points_in_grid": self.num_points_in_grid,
            "occupied_voxels": int(self.occupancy.sum()),
            "triangles": int(len(self.mesh_triangles)),
        }


def _check(obstacle_xyz_m: np.ndarray, T_base_cam: np.ndarray, config: ReconstructConfig) -> None:
    if obstacle_xyz_m.ndim != 2 or obstacle_xyz_m.shape[1] != 3:
        raise PerceptionError(f"reconstruct: obstacle_xyz_m shape {obstacle_xyz_m.shape}: expected (M, 3)")
    if T_base_cam.shape != (4, 4) or not np.all(np.isfinite(T_base_cam)):
        raise PerceptionError(f"reconstruct: T_base_cam shape {T_base_cam.shape}: expected finite (4, 4)")
    finite = int(np.all(np.isfinite(obstacle_xyz_m), axis=1).sum())
    if finite < config.min_points:
        raise PerceptionError(
            f"reconstruct: {finite} finite obstacle points of {len(obstacle_xyz_m)}; need min_points={config.min_points}"
        )


def reconstruct(obstacle_xyz_m, T_base_cam, config: ReconstructConfig) -> ReconstructResult:
    """Reconstruct the obstacles seen from one camera.

    obstacle_xyz_m (M, 3) [m] base frame (non-finite rows are dropped); T_base_cam (4, 4) the
    camera that saw them (its centre sets the extrusion direction).
    """
    t0 = time.perf_counter()
    xyz = np.asarray(obstacle_xyz_m, dtype=np.float64)
    T_base_cam = np.asarray(T_base_cam, dtype=np.float64)
    _check(xyz, T_base_cam, config)
    xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    lo, hi = np.asarray(config.origin_m), np.asarray(config.upper_m)
    in_grid = int(np.all((xyz >= lo) & (xyz < hi), axis=1).sum())
    occ = extrude_occupancy(xyz, T_base_cam[:3, 3], config.extrude_m, config.origin_m, config.voxel_m, config.shape,
                            config.surface_offset_m)
    t1 = time.perf_counter()
    verts, tris = np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)
    if config.build_mesh or config.sdf_method == "raycast":
        verts, tris = surface_mesh(occ, config.origin_m, config.voxel_m)
    t2 = time.perf_counter()
    if config.sdf_method == "edt":
        sdf = edt_sdf(occ, config.voxel_m, FREE_DISTANCE_M)
    else:
        sdf = raycast_sdf(verts, tris, config.origin_m, config.voxel_m, config.shape, FREE_DISTANCE_M)
    t3 = time.perf_counter()
    field = VoxelSdf(np.asarray(config.origin_m), config.voxel_m, sdf)
    return ReconstructResult(occ, verts, tris, field, in_grid, t1 - t0, t2 - t1, t3 - t2, time.perf_counter() - t0)
