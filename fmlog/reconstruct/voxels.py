"""Occupancy, its voxel-surface mesh and its signed distance (numpy / scipy / open3d).

Voxel (i, j, k) spans origin + [i, i+1) * voxel_m; its centre is origin + (i + 0.5) * voxel_m,
the sample location of `fmlog.field.VoxelSdf`.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt


def extrude_occupancy(xyz_m: np.ndarray, eye_m: np.ndarray, extrude_m: float, origin_m, voxel_m: float, shape,
                      offset_m: float = 0.0) -> np.ndarray:
    """Occupancy (X, Y, Z) bool: voxels on the view ray of each point (M, 3) [m] from offset_m to
    extrude_m [m] behind it (away from the camera centre eye_m (3,)), sampled every half voxel.

    offset_m ~ half a voxel removes the outward bias of voxelizing surface points (a voxel holding
    a surface point has its centre in front of the surface half the time). Points are first thinned
    to one per half-voxel cell (a 3 cm voxel face holds ~15 points at 320x240), which costs nothing
    in coverage and ~4x in time.
    """
    X, Y, Z = shape
    occ = np.zeros(X * Y * Z, dtype=bool)
    origin = np.asarray(origin_m, np.float32)
    u = (np.asarray(xyz_m, np.float32) - origin) / np.float32(voxel_m)  # voxel units
    cell = np.floor(u * 2.0).astype(np.int64)
    cell -= cell.min(axis=0)
    dims = cell.max(axis=0) + 1
    _, first = np.unique((cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2], return_index=True)
    u = u[first]
    ray = u - (np.asarray(eye_m, np.float32) - origin) / np.float32(voxel_m)
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-9)
    t0, t1 = offset_m / voxel_m, max(offset_m, extrude_m) / voxel_m
    hi = np.array(shape, dtype=np.float32)
    for t in np.linspace(t0, t1, max(1, int(np.ceil((t1 - t0) * 2.0))) + 1, dtype=np.float32):
        p = u + t * ray
        p = p[np.all((p >= 0) & (p < hi), axis=1)].astype(np.int64)  # floor, since p >= 0
        occ[(p[:, 0] * Y + p[:, 1]) * Z + p[:, 2]] = True
    return occ.reshape(shape)


def edt_sdf(occ: np.ndarray, voxel_m: float, free_distance_m: float) -> np.ndarray:
    """Signed distance (X, Y, Z) float32 [m] at voxel centres: +(outside EDT - 1/2) voxel in free
    voxels, -(inside EDT - 1/2) voxel in occupied ones (the surface sits half a voxel from a centre)."""
    if not occ.any():
        return np.full(occ.shape, free_distance_m, dtype=np.float32)
    sdf = distance_transform_edt(~occ) - 0.5  # (X, Y, Z) float64 [voxels]
    if occ.all():
        sdf[...] = -np.inf
    else:
        # Inside distances on the occupied voxels' bounding box grown by one voxel (clipped to the grid):
        # every voxel outside the box is free, and the nearest of them is never farther than the box's
        # free shell, so the result equals the whole grid's transform at a fraction of its cost.
        where = np.nonzero(occ.any((1, 2))), np.nonzero(occ.any((0, 2))), np.nonzero(occ.any((0, 1)))
        box = tuple(slice(max(int(w[0][0]) - 1, 0), min(int(w[0][-1]) + 2, n)) for w, n in zip(where, occ.shape))
        inside = occ[box]
        sdf[box][inside] = 0.5 - distance_transform_edt(inside)[inside]
    return (sdf * voxel_m).astype(np.float32)


# The four corners (as 0/1 offsets) of the face of a unit cube normal to +axis, counter-clockwise
# seen from outside; the -axis face uses the same corners reversed at offset 0.
_FACE = {
    0: np.array([[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]]),
    1: np.array([[0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]]),
    2: np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]),
}


def surface_mesh(occ: np.ndarray, origin_m, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed mesh of the occupied voxels' exposed faces: vertices (V, 3) float32 [m], triangles (F, 3) int32."""
    pad = np.pad(occ, 1)
    quads = []
    for axis in range(3):
        for sign in (1, -1):
            neighbour = np.roll(pad, -sign, axis=axis)
            ijk = np.argwhere(pad & ~neighbour) - 1  # (n, 3) voxels with an exposed face
            corners = _FACE[axis] if sign > 0 else (_FACE[axis] - np.eye(3, dtype=np.int64)[axis])[::-1]
            quads.append(ijk[:, None, :] + corners[None])  # (n, 4, 3) integer corner coordinates
    quads = np.concatenate(quads)  # (Q, 4, 3)
    if len(quads) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)
    X, Y, Z = (n + 1 for n in occ.shape)  # corner lattice
    c = quads.reshape(-1, 3)
    keys, inverse = np.unique((c[:, 0] * Y + c[:, 1]) * Z + c[:, 2], return_inverse=True)
    q = inverse.reshape(-1, 4)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    corners = np.stack([keys // (Y * Z), (keys // Z) % Y, keys % Z], axis=1)
    verts = np.asarray(origin_m) + corners * voxel_m
    return verts.astype(np.float32), tris.astype(np.int32)


def raycast_sdf(verts: np.ndarray, tris: np.ndarray, origin_m, voxel_m: float, shape, free_distance_m: float) -> np.ndarray:
    """Signed distance (X, Y, Z) float32 [m] of the voxel centres to a closed mesh (open3d RaycastingScene)."""
    import open3d as o3d

    if len(tris) == 0:
        return np.full(shape, free_distance_m, dtype=np.float32)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(verts.astype(np.float32)), o3d.core.Tensor(tris.astype(np.uint32)))
    axes = [origin_m[i] + (np.arange(n) + 0.5) * voxel_m for i, n in enumerate(shape)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3).astype(np.float32)
    d = scene.compute_signed_distance(o3d.core.Tensor(grid)).numpy()
    return d.reshape(shape).astype(np.float32)
