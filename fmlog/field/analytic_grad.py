"""The autograd bridge shared by the fields: a field's own value and hand-derived gradient."""

from __future__ import annotations

import torch


class FieldDistance(torch.autograd.Function):
    """Signed distance with the gradient the field computes itself (`field.value_and_gradient`)."""

    @staticmethod
    def forward(ctx, points_3_m, field):
        value, grad = field.value_and_gradient(points_3_m)
        ctx.save_for_backward(grad)
        return value

    @staticmethod
    def backward(ctx, grad_out):
        (grad,) = ctx.saved_tensors
        return grad * grad_out, None


class AnalyticField:
    """Mixin: differentiable `query` for a field that implements `value_and_gradient(points (3, ...))`."""

    def query(self, points_m: torch.Tensor) -> torch.Tensor:
        """points_m: (..., 3) [m] -> signed distance (...) [m], differentiable in points_m."""
        return FieldDistance.apply(points_m.movedim(-1, 0), self)

    def value(self, points_3_m: torch.Tensor) -> torch.Tensor:
        """Coordinate-major points (3, ...) [m] -> distance (...) [m] (no gradient; a field may do it cheaper)."""
        return self.value_and_gradient(points_3_m)[0]

    def prepare(self, device, dtype) -> None:
        """Build the field's tensors on device/dtype now, outside any torch.compile'd region (which
        must trace no numpy: `fmlog.optimize.compiled`)."""
        self._tensors(torch.device(device), dtype)
