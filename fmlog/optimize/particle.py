"""Particle (MPPI-style) steps: smooth Gaussian perturbations of every seed, cost-weighted mean.

Noise lives on a few knots in time, is spread to the free control points by linear interpolation
and tapered to zero at both ends (start fixed, goal kept). Particle 0 of each seed is the unperturbed
mean. The weights are softmax(-(c - c_min) / (temperature * spread)), spread = std of that seed's
particle costs, so the update is invariant to the cost's scale. For S identical seeds the noise
differs per seed, which is what spreads a `linear-batch` initialization.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from fmlog.optimize.config import OptimizeConfig


def noise_map(num_free: int, knots: int) -> np.ndarray:
    """(num_free, knots) interpolation of knot noise onto the free control points, tapered by sin(pi tau)."""
    tau = np.arange(1, num_free + 1) / (num_free + 1)  # free control points 1..C-2 -> (0, 1)
    k = max(1, min(knots, num_free))
    kt = np.linspace(0.0, 1.0, k + 2)[1:-1] if k > 1 else np.array([0.5])
    W = np.stack([np.interp(tau, kt, np.eye(k)[j]) for j in range(k)], axis=1)
    return W * np.sin(np.pi * tau)[:, None]


def particle_step(x: torch.Tensor, cost_fn: Callable[[torch.Tensor], torch.Tensor], cfg: OptimizeConfig,
                  noise_W: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """One MPPI update of the free control points x: (S, C-1, D) -> (S, C-1, D).

    cost_fn maps (S*P, C-1, D) candidates to costs (S*P,).
    """
    S, n, D = x.shape
    P = cfg.particles
    eps = torch.randn((S, P, noise_W.shape[1], D), generator=generator, dtype=x.dtype, device=generator.device)
    eps = eps.to(x.device)
    eps = cfg.particle_noise_rad * (noise_W @ eps)  # (S, P, C-1, D)
    eps[:, 0] = 0.0
    cand = x.unsqueeze(1) + eps  # (S, P, C-1, D)
    with torch.no_grad():
        c = cost_fn(cand.reshape(S * P, n, D)).reshape(S, P)
    spread = c.std(dim=1, keepdim=True).clamp_min(1e-9)
    w = torch.softmax(-(c - c.amin(dim=1, keepdim=True)) / (cfg.particle_temperature * spread), dim=1)
    return x + (w.unsqueeze(-1).unsqueeze(-1) * eps).sum(1)
