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
from fmlog.field.analytic_grad import AnalyticField
from fmlog.rotations import UNIT_QUATERNION_TOL, is_unit_quaternion
from fmlog.scene.types import OBSTACLE_KINDS, Obstacle

_TINY = 1e-30  # keeps sqrt differentiable at 0 without moving any distance measurably


class PrimitiveSdf(AnalyticField):
    """Signed distance [m] to the union of obstacles (min over them); negative inside."""

    def __init__(self, obstacles: Sequence[Obstacle]):
        self.obstacles = tuple(obstacles)
        groups: dict[str, list[Obstacle]] = {k: [] for k in OBSTACLE_KINDS}
        for i, ob in enumerate(self.obstacles):
            if ob.kind not in groups:
                raise ConfigError(f"obstacle {i} ({ob.name!r}) has kind {ob.kind!r}; allowed: {OBSTACLE_KINDS}")
            if not is_unit_quaternion(ob.quat_wxyz):
                raise ConfigError(f"obstacle {i} ({ob.name!r}) quat_wxyz {ob.quat_wxyz} is not a unit quaternion "
                                  f"(|q| must be within {UNIT_QUATERNION_TOL} of 1)")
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
            with torch.inference_mode(False):  # normal tensors wherever first built (as `VoxelSdf._tensors`)
                self._cache[key] = {k: tuple(torch.as_tensor(a, dtype=dtype, device=device) for a in arrs)
                                    for k, arrs in self._arrays.items()}
        return self._cache[key]

    def value_and_gradient(self, points_3_m: torch.Tensor):
        """Coordinate-major points (3, ...) [m] -> distance (...) [m] and its gradient (3, ...), analytic, no autograd."""
        x_m, y_m, z_m = points_3_m.detach().unbind(0)
        t = self._tensors(x_m.device, x_m.dtype)
        if not t:
            return torch.full(x_m.shape, 1e3, dtype=x_m.dtype, device=x_m.device), x_m.new_zeros((3, *x_m.shape))
        dists, grads = [], []
        for kind, (R, pos, size) in t.items():
            # Local coordinates R^T (p - pos) of every point in every obstacle, each (M, ...).
            view = (R.shape[0],) + (1,) * x_m.dim()
            rel = [c.unsqueeze(0) - pos[:, i].view(view) for i, c in enumerate((x_m, y_m, z_m))]
            local = [sum(R[:, j, i].view(view) * rel[j] for j in range(3)) for i in range(3)]
            d, g_local = _KIND_SDF[kind](local, [size[:, i].view(view) for i in range(3)])
            dists.append(d)
            grads.append(torch.stack([sum(R[:, j, i].view(view) * g_local[i] for i in range(3)) for j in range(3)]))
        d = torch.cat(dists, dim=0)  # (M, ...)
        g = torch.cat(grads, dim=1)  # (3, M, ...)
        value, arg = d.min(dim=0, keepdim=True)
        grad = g.gather(1, arg.unsqueeze(0).expand(3, *arg.shape)).squeeze(1)
        return value.squeeze(0), grad


def _norm(*parts: torch.Tensor) -> torch.Tensor:
    return sum(p * p for p in parts).clamp_min(_TINY).sqrt()


def _sign(x: torch.Tensor) -> torch.Tensor:
    return torch.where(x >= 0, 1.0, -1.0).to(x.dtype)


def _rounded(q: list[torch.Tensor]):
    """Signed distance |max(q, 0)| + min(max_i q_i, 0) of per-axis gaps q, and its gradient in q."""
    qp = [c.clamp_min(0.0) for c in q]
    outside = _norm(*qp)
    inner, arg = torch.stack(q).max(dim=0)
    is_out = inner > 0
    grad = [torch.where(is_out, qp[i] / outside, (arg == i).to(outside.dtype)) for i in range(len(q))]
    return outside + inner.clamp_max(0.0), grad


def _box(p, size):
    d, g = _rounded([p[i].abs() - 0.5 * size[i] for i in range(3)])
    return d, [g[i] * _sign(p[i]) for i in range(3)]


def _cylinder(p, size):
    r = _norm(p[0], p[1])
    d, (g_r, g_z) = _rounded([r - size[0], p[2].abs() - 0.5 * size[1]])
    return d, [g_r * p[0] / r, g_r * p[1] / r, g_z * _sign(p[2])]


def _sphere(p, size):
    n = _norm(*p)
    return n - size[0], [c / n for c in p]


_KIND_SDF = {"box": _box, "cylinder": _cylinder, "sphere": _sphere}
