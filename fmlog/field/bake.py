"""Bake a `VoxelSdf` from true primitives (the perception-free field, for tests and benchmarks)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from fmlog.errors import ConfigError
from fmlog.field.primitive import PrimitiveSdf
from fmlog.field.voxel import VoxelSdf
from fmlog.scene.types import Obstacle


def from_primitives_grid(obstacles: Sequence[Obstacle], origin_m, voxel_m: float, shape) -> VoxelSdf:
    """Sample the exact primitive SDF at the centres of an (X, Y, Z) grid with corner origin_m [m]."""
    shape = tuple(int(s) for s in shape)
    if len(shape) != 3 or min(shape) < 2:
        raise ConfigError(f"from_primitives_grid shape must be 3 sides >= 2, got {shape}")
    origin = np.asarray(origin_m, dtype=np.float64)
    axes = [torch.as_tensor(origin[i] + (np.arange(n) + 0.5) * voxel_m) for i, n in enumerate(shape)]
    grid = torch.stack(torch.meshgrid(*axes, indexing="ij"), dim=-1)  # (X, Y, Z, 3)
    field = PrimitiveSdf(obstacles)
    with torch.no_grad():
        sdf = torch.cat([field.query(chunk) for chunk in grid.reshape(-1, 3).split(65536)])
    return VoxelSdf(origin, voxel_m, sdf.reshape(shape).numpy().astype(np.float32))
