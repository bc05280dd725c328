"""Condition encoders shared by the FM and Transformer seed networks.

Sits between a `SeedCondition` (normalized start/goal, subsampled cloud) and the networks:
cloud -> PointNet++ (cloud_dim), start / goal -> one linear layer each (start_dim / goal_dim),
FM time -> sinusoidal features + MLP (time_dim).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from fmlog.errors import ConfigError
from fmlog.seed.pointnet import PointNetEncoder


@dataclass(frozen=True)
class EncodedCondition:
    """Everything the networks need from one batch of problems, encoded once.

    embedding: (B, cloud_dim + start_dim + goal_dim); cloud_tokens: (B, P2, C2 + 3);
    start / goal: (B, D) normalized; local_tokens: (B, P1, C1 + 3) level-1 set-abstraction
    centres [m] + features (the cross-attention memory).
    """

    embedding: torch.Tensor
    cloud_tokens: torch.Tensor
    start: torch.Tensor
    goal: torch.Tensor
    local_tokens: torch.Tensor | None = None

    def repeat(self, s: int) -> "EncodedCondition":
        """Broadcast every problem to S seeds: (B, ...) -> (B*S, ...)."""
        return EncodedCondition(*(None if x is None else x.repeat_interleave(s, dim=0) for x in
                                  (self.embedding, self.cloud_tokens, self.start, self.goal, self.local_tokens)))

    def for_seeds(self, s: int) -> "EncodedCondition":
        """One problem (B = 1) for S seeds: `repeat(s)`, except that local_tokens stay (1, P1, C1 + 3), one
        memory shared by every row, so the FM network's cross-attention projects it once, not S times."""
        if len(self.embedding) != 1:
            raise ValueError(f"for_seeds: the condition holds {len(self.embedding)} problems; it takes one")
        return EncodedCondition(*(None if x is None else x.repeat_interleave(s, dim=0)
                                  for x in (self.embedding, self.cloud_tokens, self.start, self.goal)), self.local_tokens)


class ConditionEncoder(nn.Module):
    """(points (B, N, 4), start (B, D), goal (B, D)[, drop_cloud (B,) bool]) -> EncodedCondition.

    With `cfg.null_cloud`, rows whose `drop_cloud` is True get the learned "no cloud" embedding and
    tokens instead of the cloud's (cloud dropout in training, the unconditional branch of
    classifier-free guidance at sampling).
    """

    def __init__(self, cfg):
        super().__init__()
        self.cloud = PointNetEncoder(cfg)
        self.start = nn.Linear(cfg.dof, cfg.start_dim)
        self.goal = nn.Linear(cfg.dof, cfg.goal_dim)
        self.null = None
        if getattr(cfg, "null_cloud", False):
            self.null = nn.ParameterDict({
                "global": nn.Parameter(torch.zeros(cfg.cloud_dim)),
                "token": nn.Parameter(torch.zeros(self.cloud.token_dim)),
                "local": nn.Parameter(torch.zeros(self.cloud.local_dim)),
            })

    def forward(self, points: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
                drop_cloud: torch.Tensor | None = None) -> EncodedCondition:
        cloud, tokens, local = self.cloud(points)
        if drop_cloud is not None:
            if self.null is None:
                raise ConfigError("drop_cloud needs a network built with ModelConfig.null_cloud=True (train with cloud dropout)")
            d = drop_cloud.view(-1, 1).to(cloud.dtype)  # (B, 1)
            cloud = (1 - d) * cloud + d * self.null["global"]
            tokens = (1 - d[:, None]) * tokens + d[:, None] * self.null["token"]
            local = (1 - d[:, None]) * local + d[:, None] * self.null["local"]
        emb = torch.cat([cloud, self.start(start), self.goal(goal)], dim=-1)
        return EncodedCondition(emb, tokens, start, goal, local)

    def without_cloud(self, enc: EncodedCondition) -> EncodedCondition:
        """`enc` with every row's cloud replaced by the learned "no cloud" condition: what `forward` gives
        with drop_cloud all True (the same values: the cloud's features are multiplied by 0 there), but
        without running PointNet++ again (the unconditional branch of classifier-free guidance)."""
        if self.null is None:
            raise ConfigError("without_cloud needs a network built with ModelConfig.null_cloud=True (train with cloud dropout)")
        n = self.null["global"].shape[0]
        emb = torch.cat([self.null["global"].expand(len(enc.embedding), n), enc.embedding[:, n:]], dim=-1)
        tokens = self.null["token"].expand_as(enc.cloud_tokens)
        local = None if enc.local_tokens is None else self.null["local"].expand_as(enc.local_tokens)
        return EncodedCondition(emb, tokens, enc.start, enc.goal, local)


class TimeEmbedding(nn.Module):
    """t: (B,) in [0, 1] -> (B, dim): sinusoidal features (DiT style, t scaled by 1000) then a 2-layer MLP."""

    def __init__(self, dim: int, max_period: float = 10000.0):
        super().__init__()
        self.dim, self.max_period = dim, max_period
        self.mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freqs = torch.exp(-math.log(self.max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
        args = 1000.0 * t.float().unsqueeze(-1) * freqs  # (B, half)
        return self.mlp(torch.cat([torch.cos(args), torch.sin(args)], dim=-1))
