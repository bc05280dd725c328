"""The deterministic Transformer initializer network (the paper's Transformer baseline).

Sits beside `fm_model`: same condition encoders, then an encoder over condition tokens
[level-2 PointNet++ tokens (+ level-1 tokens with `cross_attention`), global cloud token, start
token, goal token] and a decoder whose K learned query tokens (waypoints or control points) cross-attend to them; a linear head regresses the normalized trajectory
(B, T, D). Trained by MSE; called as `model(cond=...)`.
"""

from __future__ import annotations

import torch
from torch import nn

from fmlog.seed.conditioning import ConditionEncoder, EncodedCondition
from fmlog.seed.config import ModelConfig


class TransformerNet(nn.Module):
    """EncodedCondition -> normalized trajectory (B, T, D)."""

    kind = "transformer"

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        c = cfg.latent_dim
        self.encoder = ConditionEncoder(cfg)
        self.cloud_token = nn.Linear(self.encoder.cloud.token_dim, c)
        self.global_token = nn.Linear(cfg.cloud_dim, c)
        self.start_token = nn.Linear(cfg.start_dim, c)
        self.goal_token = nn.Linear(cfg.goal_dim, c)
        self.type_emb = nn.Parameter(torch.randn(4, c) * 0.02)  # cloud, global, start, goal
        self.local_token = nn.Linear(self.encoder.cloud.local_dim, c) if cfg.cross_attention else None

        def layer(cls):
            return cls(c, cfg.num_heads, int(c * cfg.mlp_ratio), dropout=cfg.dropout, activation="gelu",
                       batch_first=True, norm_first=True)

        self.cond_encoder = nn.TransformerEncoder(layer(nn.TransformerEncoderLayer), cfg.tf_encoder_layers,
                                                  enable_nested_tensor=False)
        self.decoder = nn.TransformerDecoder(layer(nn.TransformerDecoderLayer), cfg.tf_decoder_layers)
        self.queries = nn.Parameter(torch.randn(1, cfg.num_tokens, c) * 0.02)
        self.norm = nn.LayerNorm(c)
        self.head = nn.Linear(c, cfg.dof)

    def encode(self, points: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
               drop_cloud: torch.Tensor | None = None) -> EncodedCondition:
        """points: (B, N, 4) [m, label]; start / goal: (B, D) normalized; drop_cloud: (B,) bool, rows
        that get the learned "no cloud" condition (needs `cfg.null_cloud`)."""
        return self.encoder(points, start, goal, drop_cloud)

    def forward(self, cond: EncodedCondition) -> torch.Tensor:
        cfg = self.cfg
        emb = cond.embedding
        g, s, e = emb.split([cfg.cloud_dim, cfg.start_dim, cfg.goal_dim], dim=-1)
        memory = torch.cat([
            self.cloud_token(cond.cloud_tokens) + self.type_emb[0],
            (self.global_token(g) + self.type_emb[1]).unsqueeze(1),
            (self.start_token(s) + self.type_emb[2]).unsqueeze(1),
            (self.goal_token(e) + self.type_emb[3]).unsqueeze(1),
        ], dim=1)  # (B, P2 + 3, C)
        if self.local_token is not None:
            memory = torch.cat([memory, self.local_token(cond.local_tokens) + self.type_emb[0]], dim=1)  # (B, P2+3+P1, C)
        memory = self.cond_encoder(memory)
        h = self.decoder(self.queries.expand(emb.shape[0], -1, -1), memory)
        return self.head(self.norm(h))
