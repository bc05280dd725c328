"""The autograd bridge shared by the fields: a field's own value and hand-derived gradient."""

from __future__ import annotations

import torch


class FieldDistance(torch.autograd.Function):
    """Signed distance with the gradient the field computes itself (`field.value_and_gradient`)."""

    @staticmethod
    def forward(ctx, x_m, y_m, z_m, field):
        value, grad = field.value_and_gradient(x_m, y_m, z_m)
        ctx.save_for_backward(grad)
        return value

    @staticmethod
    def backward(ctx, grad_out):
        (grad,) = ctx.saved_tensors
        g = grad * grad_out
        return g[0], g[1], g[2], None


class AnalyticField:
    """Mixin: `query` / `query_xyz` for a field that implements `value_and_gradient(x, y, z)`."""

    def query(self, points_m: torch.Tensor) -> torch.Tensor:
        """points_m: (..., 3) [m] -> signed distance (...) [m], differentiable in points_m."""
        return self.query_xyz(points_m[..., 0], points_m[..., 1], points_m[..., 2])

    def query_xyz(self, x_m: torch.Tensor, y_m: torch.Tensor, z_m: torch.Tensor) -> torch.Tensor:
        """Same as `query` with the coordinates as three tensors of one shape (...) [m] (faster layout)."""
        return FieldDistance.apply(x_m, y_m, z_m, self)
