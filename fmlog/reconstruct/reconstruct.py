"""The reconstruct verb: the cameras' evidence -> occupancy, a surface mesh and a `VoxelSdf`.

Fourth stage of the data flow (segment -> reconstruct -> optimize). The optimizer queries the
resulting `fmlog.field.VoxelSdf` as its collision field; the mesh is what the recordings show and
what `mesh.ply` holds.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.ndimage import binary_dilation

from fmlog.errors import PerceptionError
from fmlog.field import FREE_DISTANCE_M, VoxelSdf
from fmlog.reconstruct.carve import free_along_view, robot_shadow, robot_volume, voxel_centres
from fmlog.reconstruct.config import ReconstructConfig
from fmlog.reconstruct.mesh import clean_mesh, error_text, mesh_arrays, tsdf_mesh
from fmlog.reconstruct.unknown import unknown_space
from fmlog.reconstruct.views import ObservedView
from fmlog.reconstruct.voxels import edt_sdf, extrude_occupancy, raycast_sdf, surface_mesh


_CAPSULE_OVERSHOOT_M = 2e-4  # `robot_body="capsules"`: the spheres standing for a capsule cover it to within this


@dataclass(frozen=True)
class ReconstructResult:
    """occupancy (X, Y, Z) bool; mesh: trimesh.Trimesh in the base frame [m] (empty with mesh_method
    "none"); mesh_vertices_m (V, 3) float32 and mesh_triangles (F, 3) int32, the same mesh as arrays;
    sdf: VoxelSdf on the config's grid; warnings: what went wrong without failing the stage (a view
    the mesh left out, a mesh that could not be built: the mesh is then empty, the field unaffected),
    each naming its view, for the pipeline to record on /log."""

    occupancy: np.ndarray
    mesh: trimesh.Trimesh
    mesh_vertices_m: np.ndarray
    mesh_triangles: np.ndarray
    sdf: VoxelSdf
    num_points_in_grid: int
    num_views: int
    band_voxels: int
    carved_voxels: int  # band voxels removed because a view saw through them
    robot_voxels: int  # band voxels removed because the robot occupies them
    mesh_components: int
    occupancy_s: float
    carve_s: float
    mesh_s: float  # on the mesh thread with `mesh_thread`, beside occupancy, carving and the SDF
    sdf_s: float
    time_s: float  # the whole stage, wall
    unknown_s: float = 0.0  # the never-seen space (`unknown_space`)
    views_without_obstacles: int = 0  # views with no obstacle point (they still carve what their rays prove free)
    warnings: tuple[str, ...] = ()

    def summary(self) -> dict[str, float | int | bool | str]:
        return {
            "time_s": self.time_s,
            "occupancy_s": self.occupancy_s,
            "carve_s": self.carve_s,
            "mesh_s": self.mesh_s,
            "sdf_s": self.sdf_s,
            "unknown_s": self.unknown_s,
            "views": self.num_views,
            "points_in_grid": self.num_points_in_grid,
            "band_voxels": self.band_voxels,
            "carved_voxels": self.carved_voxels,
            "robot_voxels": self.robot_voxels,
            "occupied_voxels": int(self.occupancy.sum()),
            "triangles": int(len(self.mesh_triangles)),
            "mesh_components": self.mesh_components,
            "views_without_obstacles": self.views_without_obstacles,
            "mesh_warnings": len(self.warnings),
        }


def _occupancy(views, spheres, config: ReconstructConfig):
    """Band occupancy, minus what the views prove free, minus the robot; (occ, band, carved, robot, t_band, t_carve)."""
    t0 = time.perf_counter()
    band = np.zeros(config.shape, dtype=bool)
    for v in views:
        if len(v.obstacle_xyz_m):
            band |= extrude_occupancy(v.obstacle_xyz_m, v.eye_m, config.band_m, config.origin_m, config.voxel_m,
                                      config.shape, config.surface_offset_m)
    t1 = time.perf_counter()
    occ, carved, robot = band, 0, 0
    if config.method == "carve":
        free = np.zeros(band.size, dtype=bool)
        centres = voxel_centres(tuple(config.origin_m), config.voxel_m, tuple(config.shape))
        if config.robot_shadow_m > 0:  # what the robot hides counts as occupied unless another view sees it free
            shadow = np.zeros(band.size, dtype=bool)
            for v in views:
                shadow |= robot_shadow(v, centres, config.robot_shadow_m)
            band = band | shadow.reshape(config.shape)
        hidden = None
        if config.shadow_fill_m > 0:  # where the robot hides the scene from some view (and no view frees it, below)
            hidden = np.zeros(band.size, dtype=bool)
            for v in views:
                hidden |= robot_shadow(v, centres, np.inf)  # all of its shadow
        mask = band.reshape(-1) if hidden is None else band.reshape(-1) | hidden
        cand = np.flatnonzero(mask)  # only band voxels can be carved (and shadow voxels proved free)
        for v in views:
            free[cand] |= free_along_view(v, centres[cand], config.voxel_m)
        free = free.reshape(config.shape)
        carved = int((band & free).sum())
        occ = band & ~free
        if hidden is not None:
            steps = int(round(config.shadow_fill_m / config.voxel_m))
            fillable = hidden.reshape(config.shape) & ~free
            if steps > 0 and occ.any() and fillable.any():
                occ = binary_dilation(occ, iterations=steps, mask=occ | fillable)
        if spheres is not None:
            body = robot_volume(spheres, config.robot_clearance_m, config.origin_m, config.voxel_m, config.shape)
            robot = int((occ & body).sum())
            occ = occ & ~body
    return occ, int(band.sum()), carved, robot, t1 - t0, time.perf_counter() - t1


def _robot_spheres(robot_q_rad, body: str = "spheres") -> np.ndarray | None:
    """(F * K, 4) [m] the robot's body as spheres (xyz, radius) at configurations (F, 6) [rad], None for None /
    none. body "spheres": the optimizer's sphere model (it covers the capsules with up to 2 cm of
    overshoot); "capsules": the checker's capsules, as the same fit (`fmlog.robot.spheres`) with an
    overshoot of `_CAPSULE_OVERSHOOT_M`."""
    if robot_q_rad is None or not len(robot_q_rad):
        return None
    from fmlog.robot import load_ur5e

    robot = load_ur5e()
    q = np.asarray(robot_q_rad, dtype=np.float64).reshape(-1, 6)
    if body == "spheres":
        return robot.spheres(q).reshape(-1, 4)
    link, centre_link, radius = _capsule_body()
    T = np.asarray(robot.link_poses(q))[:, link]  # (F, K, 4, 4)
    centres = np.einsum("fkij,kj->fki", T[..., :3, :3], centre_link) + T[..., :3, 3]  # (F, K, 3)
    return np.concatenate([centres, np.broadcast_to(radius[:, None], (*centres.shape[:2], 1))], axis=-1).reshape(-1, 4)


@functools.lru_cache(maxsize=1)
def _capsule_body() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`fmlog.robot.spheres.fit_sphere_model` of the capsules at `_CAPSULE_OVERSHOOT_M`: link (K,), centres in
    their links (K, 3) [m], radii (K,) [m]."""
    from fmlog.robot.spheres import fit_sphere_model

    return fit_sphere_model(_CAPSULE_OVERSHOOT_M)


def _grown(spheres: np.ndarray, num_configs: int, clearance_m, default_m: float) -> np.ndarray:
    """spheres (F * K, 4) with each configuration's radii grown by its clearance (F,) [m] minus default_m."""
    out = spheres.reshape(num_configs, -1, 4).copy()
    out[..., 3] += (np.asarray(clearance_m, dtype=np.float64) - default_m)[:, None]
    return out.reshape(-1, 4)


def reconstruct(views: Sequence[ObservedView], config: ReconstructConfig, robot_q_rad=None) -> ReconstructResult:
    """Reconstruct the obstacles seen by one or more cameras.

    views: the cameras' depth images, poses and obstacle points (`ObservedView`); robot_q_rad (F, 6)
    [rad]: configurations the robot is known to occupy (start and goal), whose volume is free by
    definition (method "carve" only). The first is freed config.robot_clearance_m beyond its spheres
    (the camera sees the robot there, and stray robot points need covering), the others (the goals)
    config.goal_clearance_m when it is set. Whatever lies within that clearance is freed too,
    obstacle or not.
    """
    t0 = time.perf_counter()
    views = list(views)
    if not views:
        raise PerceptionError("reconstruct: no views; need at least one ObservedView")
    n_points = sum(len(v.obstacle_xyz_m) for v in views)
    if n_points < config.min_points:
        raise PerceptionError(f"reconstruct: {n_points} finite obstacle points over {len(views)} view(s); "
                              f"need min_points={config.min_points}")
    if robot_q_rad is not None and np.asarray(robot_q_rad).reshape(-1, 6).shape[0] * 6 != np.asarray(robot_q_rad).size:
        raise PerceptionError(f"reconstruct: robot_q_rad shape {np.shape(robot_q_rad)}: expected (F, 6)")
    lo, hi = np.asarray(config.origin_m), np.asarray(config.upper_m)
    in_grid = int(sum(np.all((v.obstacle_xyz_m >= lo) & (v.obstacle_xyz_m < hi), axis=1).sum() for v in views))
    q = None if robot_q_rad is None else np.asarray(robot_q_rad, dtype=np.float64).reshape(-1, 6)
    spheres = _robot_spheres(q, config.robot_body)  # (F * K, 4) the robot at the configurations it is known to occupy
    if spheres is not None and config.goal_clearance_m is not None:  # q[0] keeps robot_clearance_m (added later)
        spheres = _grown(spheres, len(q), [config.robot_clearance_m] + [config.goal_clearance_m] * (len(q) - 1),
                         config.robot_clearance_m)
    occ, n_band, n_carved, n_robot, t_band, t_carve = _occupancy(views, spheres, config)
    pending = None
    if config.mesh_method == "tsdf" and config.mesh_thread:  # beside the SDF: scipy's EDT releases the GIL
        pending = _mesh_pool().submit(_timed_mesh, views, occ, config)
    t1 = time.perf_counter()
    if config.sdf_method == "edt":
        sdf = edt_sdf(occ, config.voxel_m, FREE_DISTANCE_M)
    else:
        sdf = raycast_sdf(*surface_mesh(occ, config.origin_m, config.voxel_m), config.origin_m, config.voxel_m,
                          config.shape, FREE_DISTANCE_M)
    t_sdf = time.perf_counter() - t1
    unknown, t_unknown = None, 0.0
    if config.unknown_space:
        t2 = time.perf_counter()
        unknown = unknown_space(views, spheres, config)
        t_unknown = time.perf_counter() - t2
    if pending is not None:
        mesh, n_parts, t_mesh, warnings = pending.result()
    else:
        mesh, n_parts, t_mesh, warnings = _timed_mesh(views, occ, config)
    verts, tris = mesh_arrays(mesh)
    field = VoxelSdf(np.asarray(config.origin_m), config.voxel_m, sdf, unknown_space=unknown)
    return ReconstructResult(occ, mesh, verts, tris, field, in_grid, len(views), n_band, n_carved, n_robot, n_parts,
                             t_band, t_carve, t_mesh, t_sdf, time.perf_counter() - t0, t_unknown,
                             sum(1 for v in views if not len(v.obstacle_xyz_m)), tuple(warnings))


def _timed_mesh(views, occ, config: ReconstructConfig) -> tuple[trimesh.Trimesh, int, float, list[str]]:
    """The cleaned display mesh of config.mesh_method, its component count, the seconds it took (on
    its own thread with `mesh_thread`) and its warnings. The optimizer never reads the mesh, so no
    failure of it fails the stage: the mesh is then empty and a warning names the views and the error."""
    t0 = time.perf_counter()
    mesh, n_parts, warnings = trimesh.Trimesh(), 0, []
    try:
        if config.mesh_method == "tsdf":
            raw, warnings = tsdf_mesh(views, config.mesh_voxel_m, config.mesh_trunc_m, config.mesh_depth_max_m)
            mesh, n_parts = clean_mesh(raw, config.min_component_faces)
        elif config.mesh_method == "voxels":
            mesh = trimesh.Trimesh(*surface_mesh(occ, config.origin_m, config.voxel_m), process=False)
    except Exception as err:  # noqa: BLE001  display only: recorded as a warning, never fatal
        names = ", ".join(v.name for v in views)
        warnings = [*warnings, f"reconstruct({names}): mesh_method {config.mesh_method!r} failed "
                               f"({type(err).__name__}: {error_text(err)}); planning goes on with no mesh"]
        mesh, n_parts = trimesh.Trimesh(), 0
    return mesh, n_parts, time.perf_counter() - t0, warnings


_MESH_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (owning pid, pool)


def _mesh_pool() -> ThreadPoolExecutor:
    """One mesh thread per process, started on first use (`ReconstructConfig.mesh_thread`); a forked
    child, which inherits the pool but not its thread, starts its own."""
    global _MESH_POOL
    if _MESH_POOL is None or _MESH_POOL[0] != os.getpid():
        _MESH_POOL = (os.getpid(), ThreadPoolExecutor(max_workers=1, thread_name_prefix="fmlog-mesh"))
    return _MESH_POOL[1]
