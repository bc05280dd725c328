"""Collision fields: signed distance [m] of the workspace, queried by the optimizer.

Sits between perception and planning: `reconstruct` bakes a `VoxelSdf` from the sensed scene,
`scene` gives the true primitives (`PrimitiveSdf`), and `optimize` queries either through the same
`query(points_m) -> distance_m` call. Both fields keep their tensors on the host and move a cached
copy to whatever device/dtype the query points have (no `.to(device)` on the field).
"""

from fmlog.field.bake import from_primitives_grid  # noqa: F401
from fmlog.field.primitive import PrimitiveSdf  # noqa: F401
from fmlog.field.unknown import UnknownSpace  # noqa: F401
from fmlog.field.voxel import FREE_DISTANCE_M, SignedDistanceField, VoxelSdf  # noqa: F401
