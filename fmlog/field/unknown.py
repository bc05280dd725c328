"""What the cameras never saw, as fields the optimizer can read beside the collision field.

`reconstruct` knows, per voxel, whether a ray proved it free, it was observed occupied, or no camera
saw it. `UnknownSpace` carries the third state as two signed distances [m] (negative inside, on a
coarser grid than the collision field): to all never-seen space, and to the part of it that the
robot's own silhouette hid from the cameras. A `VoxelSdf` made by `reconstruct` holds one as
`unknown_space`; the optimizer's "unknown" cost term reads it (`OptimizeConfig.unknown_weight`,
`hidden_weight`); a field without one (the true primitives) has no unknown space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmlog.field.voxel import VoxelSdf


@dataclass(frozen=True)
class UnknownSpace:
    """unknown: signed distance [m] to the never-seen space; hidden: to the never-seen space behind
    the robot's silhouette (a subset of it). Both `VoxelSdf`s on the same grid (free beyond it)."""

    unknown: VoxelSdf
    hidden: VoxelSdf

    @classmethod
    def from_arrays(cls, origin_m, voxel_m: float, unknown_m: np.ndarray, hidden_m: np.ndarray) -> "UnknownSpace":
        """From the grids as recorded: origin_m (3,) [m], voxel_m [m], unknown_m and hidden_m (X, Y, Z) float32 [m]."""
        return cls(VoxelSdf(origin_m, voxel_m, unknown_m), VoxelSdf(origin_m, voxel_m, hidden_m))
