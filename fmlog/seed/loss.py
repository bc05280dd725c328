"""Training objectives of the seed networks, on normalized trajectories.

Sits between `train` and the networks: the conditional Flow Matching loss on the straight path
x_t = (1 - t) x_0 + t x_1 with target x_1 - x_0, and the Transformer's MSE regression.
"""

from __future__ import annotations

import torch

from fmlog.seed.conditioning import EncodedCondition


def fm_loss(model, x1: torch.Tensor, cond: EncodedCondition, generator: torch.Generator | None = None) -> torch.Tensor:
    """x1: (B, T, D) normalized data; x0 ~ N(0, I), t ~ U[0, 1] -> scalar mean squared velocity error."""
    x0 = torch.randn(x1.shape, generator=generator, device=x1.device, dtype=x1.dtype)
    t = torch.rand(x1.shape[0], generator=generator, device=x1.device, dtype=x1.dtype)
    xt = (1 - t[:, None, None]) * x0 + t[:, None, None] * x1
    return ((model(x=xt, t=t, cond=cond) - (x1 - x0)) ** 2).mean()


def regression_loss(model, x1: torch.Tensor, cond: EncodedCondition, generator: torch.Generator | None = None) -> torch.Tensor:
    """x1: (B, T, D) normalized data -> scalar MSE of the deterministic prediction (generator unused)."""
    return ((model(cond=cond) - x1) ** 2).mean()
