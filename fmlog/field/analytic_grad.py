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
