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

FREE_DISTANCE_M = 1.0  # distance reported outside a VoxelSdf's grid [m]

# Corner offsets of a voxel cell, (8, 3) in {0, 1}^3, x slowest.
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.int64)


class SignedDistanceField(Protocol):
    """What the optimizer needs of a field: points (..., 3) [m] -> signed distance (...) [m]."""

    def query(self, points_m: torch.Tensor) -> torch.Tensor: ...


class VoxelSdf:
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
            flat = torch.as_tensor(self.sdf_m.reshape(-1), device=device).to(dtype)
            X, Y, Z = self.shape
            strides = torch.tensor([Y * Z, Z, 1], dtype=torch.long, device=device)
            corner_offsets = torch.as_tensor(_CORNERS, device=device) @ strides  # (8,)
            corners = torch.as_tensor(_CORNERS, dtype=dtype, device=device)
            origin = torch.as_tensor(self.origin_m, dtype=dtype, device=device)
            hi = torch.tensor([X - 1, Y - 1, Z - 1], dtype=dtype, device=device)
            self._cache[key] = (flat, strides, corner_offsets, corners, origin, hi)
        return self._cache[key]

    def query(self, points_m: torch.Tensor) -> torch.Tensor:
        """Trilinear signed distance. points_m: (..., 3) [m] -> (...) [m], differentiable in points_m."""
        return _TrilinearSdf.apply(points_m, self)

    def value_and_gradient(self, points_m: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """points_m: (..., 3) [m] -> distance (...) [m] and its spatial gradient (..., 3), no autograd."""
        flat, strides, offsets, corners, origin, hi = self._tensors(points_m.device, points_m.dtype)
        u = (points_m.detach() - origin) / self.voxel_m - 0.5  # continuous centre index, (..., 3)
        outside = ((u < -0.5) | (u > hi + 0.5)).any(dim=-1)
        uc = torch.minimum(u.clamp_min(0.0), hi)
        i0 = torch.minimum(uc.floor(), hi - 1.0)
        f = uc - i0  # (..., 3) in [0, 1]
        base = (i0.long() * strides).sum(dim=-1, keepdim=True)  # (..., 1)
        v = flat[base + offsets]  # (..., 8)
        w = torch.where(corners.bool(), f.unsqueeze(-2), 1.0 - f.unsqueeze(-2))  # (..., 8, 3)
        wx, wy, wz = w.unbind(-1)
        sign = 2.0 * corners - 1.0  # (8, 3): d w / d f
        value = (v * wx * wy * wz).sum(-1)
        gx = (v * sign[:, 0] * wy * wz).sum(-1)
        gy = (v * wx * sign[:, 1] * wz).sum(-1)
        gz = (v * wx * wy * sign[:, 2]).sum(-1)
        interior = (u >= 0.0) & (u <= hi)  # clamped coordinates carry no gradient
        grad = torch.stack([gx, gy, gz], dim=-1) * interior / self.voxel_m
        value = torch.where(outside, torch.full_like(value, self.free_distance_m), value)
        grad = torch.where(outside.unsqueeze(-1), torch.zeros_like(grad), grad)
        return value, grad


class _TrilinearSdf(torch.autograd.Function):
    @staticmethod
    def forward(ctx, points_m, field: VoxelSdf):
        value, grad = field.value_and_gradient(points_m)
        ctx.save_for_backward(grad)
        return value

    @staticmethod
    def backward(ctx, grad_out):
        (grad,) = ctx.saved_tensors
        return grad_out.unsqueeze(-1) * grad, None
