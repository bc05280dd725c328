"""The Flow Matching velocity network u_phi(x_t, t | cloud, start, goal).

Sits at the heart of the `fm-K` initializers: a normalized trajectory (B, K, D) becomes K tokens
(K = 128 waypoints or 16 B-spline control points, `fmlog.seed.representation`)
(channel-lifting linear + learnable positional embedding), passes a U-shaped stack of
SE-Transformer blocks (input blocks, middle block, output blocks that concatenate the matching
input block's output and project back), and a linear head outputs the velocity (B, T, D).
Called as `model(x=..., t=..., cond=...)` (flow_matching convention); `cond` is an
`EncodedCondition` from `model.encode(...)`, so S seeds share one condition encoding.
"""

from __future__ import annotations

import torch
from torch import nn

from fmlog.seed.conditioning import ConditionEncoder, EncodedCondition, TimeEmbedding
from fmlog.seed.config import ModelConfig
from fmlog.seed.se_block import FinalLayer, SETransformerBlock


class FlowMatchingNet(nn.Module):
    """Velocity field on normalized trajectories."""

    kind = "fm"

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        c, cd = cfg.latent_dim, cfg.cond_dim
        self.encoder = ConditionEncoder(cfg)
        self.time = TimeEmbedding(cfg.time_dim)
        self.lift = nn.Linear(cfg.dof, c)
        self.pos = nn.Parameter(torch.randn(1, cfg.num_tokens, c) * 0.02)
        self.memory = nn.Linear(self.encoder.cloud.local_dim, c) if cfg.cross_attention else None

        def block():
            return SETransformerBlock(c, cd, cfg.num_heads, cfg.mlp_ratio, cfg.num_tokens, cfg.se_reduction,
                                      cross_attention=cfg.cross_attention)

        half = (cfg.num_layers - 1) // 2
        self.in_blocks = nn.ModuleList(block() for _ in range(half))
        self.mid_block = block()
        self.out_blocks = nn.ModuleList(block() for _ in range(half))
        self.skip_proj = nn.ModuleList(nn.Linear(2 * c, c) for _ in range(half))
        self.final = FinalLayer(c, cd, cfg.dof)

    def encode(self, points: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
               drop_cloud: torch.Tensor | None = None) -> EncodedCondition:
        """points: (B, N, 4) [m, label]; start / goal: (B, D) normalized; drop_cloud: (B,) bool, rows
        that get the learned "no cloud" condition (needs `cfg.null_cloud`)."""
        return self.encoder(points, start, goal, drop_cloud)

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: EncodedCondition) -> torch.Tensor:
        """x: (B, K, D) normalized x_t (K tokens: waypoints or control points), t: (B,) or scalar in
        [0, 1] -> velocity (B, K, D). cond.local_tokens may hold one memory (1, P1, ...) for every row
        (`EncodedCondition.for_seeds`): it is then projected once."""
        t = t.expand(x.shape[0]) if t.ndim == 0 else t
        c = torch.cat([cond.embedding, self.time(t)], dim=-1)  # (B, cond_dim)
        mem = None if self.memory is None else self.memory(cond.local_tokens)  # (B or 1, P1, C)
        h = self.lift(x) + self.pos
        skips = []
        for blk in self.in_blocks:
            h = blk(h, c, mem)
            skips.append(h)
        h = self.mid_block(h, c, mem)
        for blk, proj in zip(self.out_blocks, self.skip_proj):
            h = blk(proj(torch.cat([h, skips.pop()], dim=-1)), c, mem)
        return self.final(h, c)
