"""A signed distance field sampled on a voxel grid, queried by trilinear interpolation.

Produced by `reconstruct` (or baked from primitives by `fmlog.field.bake`), consumed by
`optimize`. Samples sit at voxel centres `origin_m + (i + 0.5) * voxel_m`; values are negative
inside obstacles. Between the outermost centres and the grid's faces the edge value is held; beyond
the faces the space is free (`FREE_DISTANCE_M`, zero gradient).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch

from fmlog.errors import ConfigError
from fmlog.field.analytic_grad import AnalyticField

FREE_DISTANCE_M = 1.0  # distance reported outside a VoxelSdf's grid [m]

# Corner offsets of a voxel cell, (8, 3) in {0, 1}^3, x slowest.
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.int64)


class SignedDistanceField(Protocol):
    """What the optimizer needs of a field: points (..., 3) [m] -> signed distance (...) [m]."""

    def query(self, points_m: torch.Tensor) -> torch.Tensor: ...


class VoxelSdf(AnalyticField):
    """Signed distance [m] on a regular grid.

    origin_m: (3,) [m] grid corner; voxel_m: edge length [m]; sdf_m: (X, Y, Z) float32 [m].
    """

    def __init__(self, origin_m, voxel_m: float, sdf_m: np.ndarray, free_distance_m: float = FREE_DISTANCE_M):
        origin = np.asarray(origin_m, dtype=np.float64).reshape(-1)
        sdf = np.asarray(sdf_m)
        if origin.shape != (3,):
            raise ConfigError(f"VoxelSdf origin_m must have 3 values, got shape {np.shape(origin_m)}")
        if not (np.isfinite(voxel_m) and voxel_m > 0):
            raise ConfigError(f"VoxelSdf voxel_m must be a positive finite length [m], got {voxel_m!r}")
        if sdf.ndim != 3 or min(sdf.shape) < 2:
            raise ConfigError(f"VoxelSdf sdf_m must be (X, Y, Z) with every side >= 2, got shape {sdf.shape}")
        if not np.all(np.isfinite(sdf)):
            raise ConfigError("VoxelSdf sdf_m contains NaN or inf values; all samples must be finite")
        self.origin_m = origin
        self.voxel_m = float(voxel_m)
        self.sdf_m = sdf.astype(np.float32, copy=False)
        self.free_distance_m = float(free_distance_m)
        self._cache: dict[tuple, tuple[torch.Tensor, ...]] = {}

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.sdf_m.shape)

    def _tensors(self, device: torch.device, dtype: torch.dtype):
        key = (str(device), dtype)
        if key not in self._cache:
            X, Y, Z = self.shape
            flat = torch.as_tensor(self.sdf_m.reshape(-1), device=device).to(dtype)
            offsets = torch.as_tensor(_CORNERS @ np.array([Y * Z, Z, 1]), device=device)  # (8,)
            self._cache[key] = (flat, offsets)
        return self._cache[key]

    def value_and_gradient(self, x_m, y_m, z_m):
        """Coordinates (...) [m] -> distance (...) [m] and its gradient (3, ...) [m/m], no autograd."""
        flat, offsets = self._tensors(x_m.device, x_m.dtype)
        shape = x_m.shape
        base = torch.zeros(shape, dtype=torch.long, device=x_m.device)
        outside = torch.zeros(shape, dtype=torch.bool, device=x_m.device)
        frac, interior = [], []
        for coord, o, n, stride in zip((x_m, y_m, z_m), self.origin_m, self.shape, (self.shape[1] * self.shape[2], self.shape[2], 1)):
            u = (coord.detach() - o) * (1.0 / self.voxel_m) - 0.5  # continuous centre index
            outside |= (u < -0.5) | (u > n - 0.5)
            interior.append((u >= 0.0) & (u <= n - 1))  # clamped coordinates carry no gradient
            uc = u.clamp(0.0, n - 1)
            i0 = uc.floor().clamp_max(n - 2)
            frac.append(uc - i0)
            base += i0.long() * stride
        fx, fy, fz = frac
        v = flat[base.unsqueeze(0) + offsets.view(8, *([1] * len(shape)))]  # (8, ...), x slowest
        v = v.view(4, 2, *shape)
        dz = v[:, 1] - v[:, 0]  # (4, ...)
        cz = v[:, 0] + fz * dz
        cz, dz = cz.view(2, 2, *shape), dz.view(2, 2, *shape)
        dy = cz[:, 1] - cz[:, 0]  # (2, ...)
        cy = cz[:, 0] + fy * dy
        dzy = dz[:, 0] + fy * (dz[:, 1] - dz[:, 0])  # (2, ...)
        gx = cy[1] - cy[0]
        value = cy[0] + fx * gx
        gy = dy[0] + fx * (dy[1] - dy[0])
        gz = dzy[0] + fx * (dzy[1] - dzy[0])
        inv = 1.0 / self.voxel_m
        grad = torch.stack([gx * interior[0], gy * interior[1], gz * interior[2]]) * (inv * ~outside)
        value = torch.where(outside, self.free_distance_m, value)
        return value, grad
