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

    origin_m: (3,) [m] grid corner; voxel_m: edge length [m]; sdf_m: (X, Y, Z) float32 [m];
    unknown_space: what the cameras never saw (`fmlog.field.unknown.UnknownSpace`), None when the
    field knows nothing of it (a field baked from the truth, or one reconstructed without it).
    """

    # Its tensors keep their shapes from problem to problem (one grid size), so a compiled cost built on
    # it does not recompile per problem (`OptimizeConfig.compile` compiles only on such fields).
    static_shapes = True

    def __init__(self, origin_m, voxel_m: float, sdf_m: np.ndarray, free_distance_m: float = FREE_DISTANCE_M,
                 unknown_space=None):
        origin = np.array(origin_m, dtype=np.float64).reshape(-1)  # own copy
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
        self.unknown_space = unknown_space
        self._cache: dict[tuple, tuple[torch.Tensor, ...]] = {}

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.sdf_m.shape)

    def _tensors(self, device: torch.device, dtype: torch.dtype):
        key = (str(device), dtype)
        if key not in self._cache:
            # Normal tensors even when first asked for under inference mode (the optimizer's): a compiled
            # cost guards on their kind, and a field is queried both inside and outside `optimize`.
            with torch.inference_mode(False):
                X, Y, Z = self.shape
                flat = torch.tensor(self.sdf_m.reshape(-1), dtype=dtype, device=device)  # a copy (sdf_m may be read-only)
                offsets = torch.as_tensor(_CORNERS @ np.array([Y * Z, Z, 1]), device=device)  # (8,)
                col = lambda v, t=dtype: torch.as_tensor(np.asarray(v), dtype=t, device=device).view(3, 1)  # noqa: E731
                n = np.array(self.shape, dtype=np.float64)
                self._cache[key] = (flat, offsets, col(self.origin_m), col(n - 0.5), col(n - 1), col(n - 2),
                                    col([Y * Z, Z, 1], torch.long))
        return self._cache[key]

    def _corners(self, points_3_m: torch.Tensor):
        """(3, N) points -> the 8 corner samples (4, 2, N), fractions fx, fy, fz (N,), outside (N,), interior (3, N)."""
        flat, offsets, origin, upper, last, below_last, stride = self._tensors(points_3_m.device, points_3_m.dtype)
        p = points_3_m.detach().reshape(3, -1)  # (3, N)
        u = (p - origin) * (1.0 / self.voxel_m) - 0.5  # continuous centre index
        outside = ((u < -0.5) | (u > upper)).any(0)  # (N,)
        interior = (u >= 0.0) & (u <= last)  # clamped coordinates carry no gradient
        uc = torch.minimum(u.clamp_min(0.0), last)
        i0 = torch.minimum(uc.floor(), below_last)
        fx, fy, fz = (uc - i0).unbind(0)
        base = (i0.long() * stride).sum(0)  # (N,)
        v = torch.take(flat, base + offsets.view(8, 1)).view(4, 2, -1)  # (8, N) corners, x slowest
        return v, fx, fy, fz, outside, interior

    def value(self, points_3_m: torch.Tensor) -> torch.Tensor:
        """Coordinate-major points (3, ...) [m] -> distance (...) [m]: `value_and_gradient`'s value without
        the gradient's arithmetic (the feasibility estimate's many queries need no gradient)."""
        v, fx, fy, fz, outside, _ = self._corners(points_3_m)
        cz = (v[:, 0] + fz * (v[:, 1] - v[:, 0])).view(2, 2, -1)  # (2, 2, N)
        cy = cz[:, 0] + fy * (cz[:, 1] - cz[:, 0])  # (2, N)
        value = cy[0] + fx * (cy[1] - cy[0])
        return torch.where(outside, self.free_distance_m, value).view(points_3_m.shape[1:])

    def value_and_gradient(self, points_3_m: torch.Tensor):
        """Coordinate-major points (3, ...) [m] -> distance (...) [m] and its gradient (3, ...) [m/m], no autograd."""
        shape = points_3_m.shape[1:]
        v, fx, fy, fz, outside, interior = self._corners(points_3_m)
        dz = v[:, 1] - v[:, 0]  # (4, N)
        cz = v[:, 0] + fz * dz
        cz, dz = cz.view(2, 2, -1), dz.view(2, 2, -1)
        dy = cz[:, 1] - cz[:, 0]  # (2, N)
        cy = cz[:, 0] + fy * dy
        dzy = dz[:, 0] + fy * (dz[:, 1] - dz[:, 0])  # (2, N)
        gx = cy[1] - cy[0]
        value = cy[0] + fx * gx
        gy = dy[0] + fx * (dy[1] - dy[0])
        gz = dzy[0] + fx * (dzy[1] - dzy[0])
        grad = torch.stack([gx, gy, gz]) * interior * (~outside * (1.0 / self.voxel_m))
        value = torch.where(outside, self.free_distance_m, value)
        return value.view(shape), grad.view(3, *shape)
