"""Exact signed distance of the scene's true primitives (boxes, cylinders, spheres).

The ground-truth field: `scene` obstacles in, `query(points_m)` out, differentiable by autograd.
Used by the optimizer when it is given the true scene, by tests and to bake voxel grids.
Obstacle conventions are those of `fmlog.scene.types` (box size = full extents; cylinder axis =
local z; quaternions wxyz).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from fmlog.errors import ConfigError
from fmlog.scene.types import OBSTACLE_KINDS, Obstacle

_TINY = 1e-30  # keeps sqrt differentiable at 0 without moving any distance measurably


def _safe_norm(x: torch.Tensor) -> torch.Tensor:
    return (x * x).sum(-1).clamp_min(_TINY).sqrt()


class PrimitiveSdf:
    """Signed distance [m] to the union of obstacles (min over them); negative inside."""

    def __init__(self, obstacles: Sequence[Obstacle]):
        self.obstacles = tuple(obstacles)
        groups: dict[str, list[Obstacle]] = {k: [] for k in OBSTACLE_KINDS}
        for i, ob in enumerate(self.obstacles):
            if ob.kind not in groups:
                raise ConfigError(f"obstacle {i} ({ob.name!r}) has kind {ob.kind!r}; allowed: {OBSTACLE_KINDS}")
            q = np.asarray(ob.quat_wxyz, dtype=np.float64)
            if not np.isclose(np.linalg.norm(q), 1.0, atol=1e-3):
                raise ConfigError(f"obstacle {i} ({ob.name!r}) quat_wxyz {ob.quat_wxyz} is not a unit quaternion")
            groups[ob.kind].append(ob)
        self._arrays = {}
        for kind, obs in groups.items():
            if not obs:
                continue
            T = np.stack([o.T_base_obstacle() for o in obs])  # (M, 4, 4)
            size = np.array([o.size_m for o in obs], dtype=np.float64)  # (M, 3)
            self._arrays[kind] = (T[:, :3, :3], T[:, :3, 3], size)
        self._cache: dict[tuple, dict] = {}

    def _tensors(self, device, dtype) -> dict:
        key = (str(device), dtype)
        if key not in self._cache:
            self._cache[key] = {
                k: tuple(torch.as_tensor(a, dtype=dtype, device=device) for a in arrs) for k, arrs in self._arrays.items()
            }
        return self._cache[key]

    def query(self, points_m: torch.Tensor) -> torch.Tensor:
        """points_m: (..., 3) [m] -> signed distance (...) [m] (1e3 everywhere when there are no obstacles)."""
        t = self._tensors(points_m.device, points_m.dtype)
        dists = []
        for kind, (R, pos, size) in t.items():
            # Local coordinates of every point in every obstacle: R^T (p - pos), (..., M, 3).
            p_local = torch.einsum("mji,...mj->...mi", R, points_m.unsqueeze(-2) - pos)
            dists.append(_KIND_SDF[kind](p_local, size))
        if not dists:
            return torch.full(points_m.shape[:-1], 1e3, dtype=points_m.dtype, device=points_m.device)
        return torch.cat(dists, dim=-1).amin(dim=-1)


def _box(p: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    q = p.abs() - 0.5 * size
    return _safe_norm(q.clamp_min(0.0)) + q.amax(dim=-1).clamp_max(0.0)


def _cylinder(p: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    dr = _safe_norm(p[..., :2]) - size[:, 0]
    dz = p[..., 2].abs() - 0.5 * size[:, 1]
    q = torch.stack([dr, dz], dim=-1)
    return _safe_norm(q.clamp_min(0.0)) + q.amax(dim=-1).clamp_max(0.0)


def _sphere(p: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    return _safe_norm(p) - size[:, 0]


_KIND_SDF = {"box": _box, "cylinder": _cylinder, "sphere": _sphere}
