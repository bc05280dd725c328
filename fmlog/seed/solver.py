"""Euler integration of a velocity field from t=0 (noise) to t=1 (trajectory).

Sits between the FM network and the `fm-K` initializer: any callable `velocity(x=..., t=..., cond=...)`
works (the flow_matching call convention), which the tests exploit with analytic fields.
"""

from __future__ import annotations

from typing import Any, Callable

import torch

from fmlog.errors import ConfigError


def euler_sample(velocity: Callable[..., torch.Tensor], x0: torch.Tensor, num_steps: int, cond: Any = None) -> torch.Tensor:
    """x0: (B, T, D) at t=0 -> x at t=1 after `num_steps` uniform Euler steps (B, T, D)."""
    if isinstance(num_steps, bool) or not isinstance(num_steps, int) or num_steps < 1:
        raise ConfigError(f"num_steps = {num_steps!r}: the Euler step count must be an integer >= 1")
    x, dt = x0, 1.0 / num_steps
    for k in range(num_steps):
        t = torch.full((x.shape[0],), k * dt, dtype=x.dtype, device=x.device)
        x = x + dt * velocity(x=x, t=t, cond=cond)
    return x
