"""The obstacle surface mesh: open3d TSDF integration of the obstacle-labelled depth, cleaned with trimesh.

Each view's obstacle points (the labelled cloud, robot removed) are projected back into their camera
to give an obstacle-only depth image; open3d integrates those images into a truncated signed
distance volume and extracts its zero level set by marching cubes. The result is carried as a
`trimesh.Trimesh` (vertices in the base frame [m]): duplicate vertices merged, degenerate faces
dropped, split into connected components of which those smaller than `min_component_faces` go.
`export_mesh` / `load_mesh` write and read it as binary PLY.

Why `VoxelBlockGrid` (open3d 0.20): the legacy `ScalableTSDFVolume` extracted no triangles from these
views, `UniformTSDFVolume` works but costs ~10x (it allocates the whole cube); one view gives each
voxel weight 1, so extraction needs weight_threshold < 1 (the default 3.0 extracts nothing).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from fmlog.errors import PerceptionError, RecordingError
from fmlog.reconstruct.views import ObservedView


def tsdf_mesh(views: Sequence[ObservedView], voxel_m: float, trunc_m: float,
              far_m: float = 5.0) -> tuple[trimesh.Trimesh, list[str]]:
    """Integrate every view's obstacle depth into one TSDF volume (open3d VoxelBlockGrid); (its
    marching-cubes surface, uncleaned; one warning per view that gave nothing to the mesh).

    A view with no obstacle pixel is skipped (open3d aborts on an all-zero depth image; the view's
    free space is carved by the occupancy, which does not read the mesh); a view open3d refuses (e.g.
    every obstacle pixel beyond far_m [m]) is skipped with a warning naming it. A surface seen once has
    weight 1, so extraction keeps weights >= 0.5."""
    import open3d as o3d
    import open3d.core as o3c

    cpu = o3c.Device("CPU:0")
    grid = o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32),
                                         attr_channels=((1), (1)), voxel_size=voxel_m, block_resolution=8,
                                         block_count=2000, device=cpu)
    multiplier = trunc_m / voxel_m
    warnings = []
    for view in views:
        obstacle = np.ascontiguousarray(view.obstacle_depth())
        if not (obstacle > 0).any():
            continue
        depth = o3d.t.geometry.Image(o3c.Tensor(obstacle))
        K = o3c.Tensor(view.K, dtype=o3c.float64)
        extrinsic = o3c.Tensor(np.linalg.inv(view.T_base_cam), dtype=o3c.float64)  # base -> camera
        try:
            blocks = grid.compute_unique_block_coordinates(depth, K, extrinsic, depth_scale=1.0, depth_max=far_m,
                                                           trunc_voxel_multiplier=multiplier)
            grid.integrate(blocks, depth, K, extrinsic, depth_scale=1.0, depth_max=far_m,
                           trunc_voxel_multiplier=multiplier)
        except RuntimeError as err:  # open3d's errors are RuntimeErrors; the view is left out of the mesh
            warnings.append(f"reconstruct({view.name}): mesh: open3d refused the view's obstacle depth "
                            f"({int((obstacle > 0).sum())} pixels, {float(obstacle[obstacle > 0].min()):.2f} m "
                            f"nearest, depth_max {far_m} m): {error_text(err)}; the mesh leaves this view out")
    if grid.hashmap().size() == 0:
        return trimesh.Trimesh(), warnings
    m = grid.extract_triangle_mesh(weight_threshold=0.5)
    if m.triangle.indices.shape[0] == 0:
        return trimesh.Trimesh(), warnings
    return trimesh.Trimesh(m.vertex.positions.numpy().astype(np.float64), m.triangle.indices.numpy().astype(np.int64),
                           process=False), warnings


def error_text(err: Exception) -> str:
    """An error's message on one line; open3d's without its colour codes and C++ signature (the text
    after its last ': ')."""
    text = " ".join(re.sub(r"\x1b\[[0-9;]*m", "", str(err)).split())
    if text.startswith("[Open3D"):
        text = text.rsplit(": ", 1)[-1] or text
    return text


def clean_mesh(mesh: trimesh.Trimesh, min_component_faces: int) -> tuple[trimesh.Trimesh, int]:
    """Merge duplicate vertices, drop degenerate faces and unreferenced vertices, split into connected
    components (faces sharing an edge) and drop those under min_component_faces faces;
    (the cleaned mesh, components kept)."""
    if len(mesh.faces) == 0:
        return mesh, 0
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    if len(mesh.faces) == 0:
        return trimesh.Trimesh(), 0
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))
    sizes = np.bincount(labels)
    keep = sizes >= max(1, min_component_faces)
    mesh.update_faces(keep[labels])
    mesh.remove_unreferenced_vertices()
    return mesh, int(keep.sum())


def mesh_arrays(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """vertices (V, 3) float32 [m], triangles (F, 3) int32 (empty arrays for an empty mesh)."""
    if len(mesh.faces) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)
    return np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.int32)


def export_mesh(mesh: trimesh.Trimesh, path) -> Path:
    """Write the mesh as binary PLY (vertices in the base frame [m]); returns the path."""
    path = Path(path)
    if path.suffix.lower() != ".ply":
        raise RecordingError(f"export_mesh: {path}: the mesh is written as .ply, got suffix {path.suffix!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(mesh.export(file_type="ply", encoding="binary"))
    return path


def load_mesh(path) -> trimesh.Trimesh:
    """Read a mesh written by `export_mesh` (no processing, so vertices and faces come back as written)."""
    path = Path(path)
    if not path.is_file():
        raise PerceptionError(f"load_mesh: {path}: no such file")
    mesh = trimesh.load(path, file_type="ply", process=False, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh):
        raise PerceptionError(f"load_mesh: {path}: not a triangle mesh ({type(mesh).__name__})")
    return mesh
