"""Fitting a labelled point cloud to the fixed size the PointNet++ encoder was built for.

Sits between a `SeedCondition` / `TrainingSet` cloud (N, 4) [xyz m + label] and the encoder:
inference takes an evenly strided subset (deterministic), training a random one per sample.
"""

from __future__ import annotations

import torch


def strided_subsample(points: torch.Tensor, n: int) -> torch.Tensor:
    """points: (N, 4) -> (n, 4), deterministic: evenly spaced indices (repeats points if N < n)."""
    count = points.shape[0]
    if count >= n:
        idx = torch.linspace(0, count - 1, n, device=points.device).round().long()
    else:
        idx = torch.arange(n, device=points.device) % count
    return points[idx]


def random_subsample(points: torch.Tensor, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """points: (B, N, 4) -> (B, n, 4), an independent random subset per row (with repeats if N < n)."""
    b, count, _ = points.shape
    if count >= n:
        idx = torch.rand(b, count, generator=generator, device=points.device).argsort(dim=1)[:, :n]
    else:
        idx = torch.randint(count, (b, n), generator=generator, device=points.device)
    return torch.gather(points, 1, idx.unsqueeze(-1).expand(-1, -1, points.shape[-1]))
