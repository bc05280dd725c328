"""PointNet++ set abstraction in plain torch (no custom ops): the point-cloud condition encoder.

Sits in the condition path of both seed networks: a labelled cloud (B, N, 4) [xyz m + label]
-> two SA levels (farthest point sampling, ball query, shared MLP, max-pool) -> a global SA
-> one (B, cloud_dim) embedding. The level-2 tokens are also returned for the Transformer encoder.

Two encoders (`ModelConfig.encoder`):
- "v1" (every checkpoint before issue 23): level 1 sees raw offsets in metres inside its ball next
  to the 0/1 label, each MLP layer LayerNorm-ed per point. The geometric term is ~10x smaller than
  the bias there, and the trained networks barely read the cloud.
- "v2": offsets divided by the ball radius (unitless, in [-1, 1]), the absolute position [m] and
  an embedded label as level-1 features, and the per-point normalization of `ModelConfig.sa_norm`
  ("none": Linear + ReLU; "layer": as v1).
"""

from __future__ import annotations

import torch
from torch import nn


def farthest_point_sample(xyz_m: torch.Tensor, npoint: int) -> torch.Tensor:
    """xyz_m: (B, N, 3) -> (B, npoint) int64 indices; deterministic (starts at index 0)."""
    b, n, _ = xyz_m.shape
    idx = torch.zeros(b, npoint, dtype=torch.long, device=xyz_m.device)
    dist = torch.full((b, n), float("inf"), dtype=xyz_m.dtype, device=xyz_m.device)
    farthest = torch.zeros(b, dtype=torch.long, device=xyz_m.device)
    rows = torch.arange(b, device=xyz_m.device)
    for i in range(npoint):
        idx[:, i] = farthest
        centre = xyz_m[rows, farthest].unsqueeze(1)  # (B, 1, 3)
        dist = torch.minimum(dist, ((xyz_m - centre) ** 2).sum(-1))
        farthest = dist.argmax(-1)
    return idx


def ball_query(xyz_m: torch.Tensor, centres_m: torch.Tensor, radius_m: float, nsample: int) -> torch.Tensor:
    """Up to `nsample` neighbours within `radius_m` of each centre, padded with the first one.

    xyz_m: (B, N, 3), centres_m: (B, P, 3) -> (B, P, nsample) int64 indices into N.
    A centre is itself a point of the cloud, so every ball holds at least one point.
    """
    n = xyz_m.shape[1]
    d2 = torch.cdist(centres_m, xyz_m) ** 2  # (B, P, N)
    order = torch.arange(n, device=xyz_m.device).expand_as(d2)
    order = torch.where(d2 <= radius_m**2, order, torch.full_like(order, n))
    k = min(nsample, n)
    idx = order.topk(k, dim=-1, largest=False).values  # (B, P, k) sorted ascending, n = empty slot
    first = idx[..., :1].expand_as(idx)
    idx = torch.where(idx == n, first, idx)
    if k < nsample:
        idx = torch.cat([idx, idx[..., :1].expand(*idx.shape[:-1], nsample - k)], dim=-1)
    return idx


def gather(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """points: (B, N, C), idx: (B, ...) -> (B, ..., C)."""
    b = points.shape[0]
    flat = idx.reshape(b, -1)  # (B, P*k)
    out = torch.gather(points, 1, flat.unsqueeze(-1).expand(-1, -1, points.shape[-1]))
    return out.reshape(*idx.shape, points.shape[-1])


SA_NORMS = ("layer", "none")
LABEL_EMBED_DIM = 8  # v2: the 0/1 label as a learned 8-vector (obstacle, robot)


def shared_mlp(in_dim: int, widths: tuple[int, ...], norm: str = "layer") -> nn.Sequential:
    """Per-point MLP on the last axis: Linear (+ LayerNorm if norm == "layer") + ReLU per layer."""
    layers: list[nn.Module] = []
    for w in widths:
        layers += [nn.Linear(in_dim, w)] + ([nn.LayerNorm(w)] if norm == "layer" else []) + [nn.ReLU()]
        in_dim = w
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """One SA level: FPS centres, ball-query groups, shared MLP on [offset, feature], max-pool.

    unit_offsets: the offset xyz - centre is divided by the ball radius (unitless, |.| <= 1) instead
    of being fed in metres.
    """

    def __init__(self, npoint: int, radius_m: float, nsample: int, in_dim: int, widths: tuple[int, ...],
                 norm: str = "layer", unit_offsets: bool = False):
        super().__init__()
        self.npoint, self.radius_m, self.nsample = npoint, radius_m, nsample
        self.offset_scale = 1.0 / radius_m if unit_offsets else 1.0
        self.mlp = shared_mlp(in_dim + 3, widths, norm)

    def forward(self, xyz_m: torch.Tensor, feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """xyz_m: (B, N, 3), feat: (B, N, C) -> centres (B, P, 3), features (B, P, widths[-1])."""
        centres = gather(xyz_m, farthest_point_sample(xyz_m, self.npoint))  # (B, P, 3)
        groups = ball_query(xyz_m, centres, self.radius_m, self.nsample)  # (B, P, k)
        offsets = (gather(xyz_m, groups) - centres.unsqueeze(2)) * self.offset_scale  # (B, P, k, 3)
        local = torch.cat([offsets, gather(feat, groups)], dim=-1)
        return centres, self.mlp(local).amax(dim=2)  # (B, P, C')


class PointNetEncoder(nn.Module):
    """2 SA levels + global SA: (B, N, 4) cloud -> (B, cloud_dim), level-2 tokens (B, P2, C2 + 3) and
    level-1 tokens (B, P1, C1 + 3)."""

    def __init__(self, cfg):
        super().__init__()
        m1, m2, m3 = cfg.sa_mlp
        v2 = getattr(cfg, "encoder", "v1") == "v2"
        norm = getattr(cfg, "sa_norm", "layer") if v2 else "layer"
        self.label_embed = nn.Embedding(2, LABEL_EMBED_DIM) if v2 else None
        in1 = LABEL_EMBED_DIM + 3 if v2 else 1  # v2: [label embedding, absolute xyz m]
        self.sa1 = SetAbstraction(cfg.sa_npoints[0], cfg.sa_radii_m[0], cfg.sa_nsample[0], in1, m1, norm, unit_offsets=v2)
        self.sa2 = SetAbstraction(cfg.sa_npoints[1], cfg.sa_radii_m[1], cfg.sa_nsample[1], m1[-1], m2, norm, unit_offsets=v2)
        self.global_mlp = shared_mlp(m2[-1] + 3, m3, norm)
        self.token_dim = m2[-1] + 3
        self.local_dim = m1[-1] + 3

    def forward(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """points: (B, N, 4) [m, label] -> global (B, cloud_dim), tokens (B, P2, C2 + 3), local (B, P1, C1 + 3)."""
        xyz, label = points[..., :3], points[..., 3:4]
        if self.label_embed is not None:
            label = torch.cat([self.label_embed(label[..., 0].round().long().clamp(0, 1)), xyz], dim=-1)  # (B, N, 8 + 3)
        c1, f1 = self.sa1(xyz, label)
        c2, f2 = self.sa2(c1, f1)
        tokens = torch.cat([c2, f2], dim=-1)  # (B, P2, C2+3)
        return self.global_mlp(tokens).amax(dim=1), tokens, torch.cat([c1, f1], dim=-1)
