"""The SE-Transformer block with AdaLN-Zero modulation: the unit the FM velocity network stacks.

Sits inside `fm_model.FlowMatchingNet`. A block = self-attention and MLP sublayers, each
LayerNorm -> (1 + scale) * x + shift -> sublayer -> gate * ... added to the residual; the MLP branch
is re-weighted per token by squeeze-and-excitation. Scale, shift and gate come from the condition
embedding through a zero-initialized linear layer, so every block starts as the identity (DiT).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """x: (B, T, C), shift / scale: (B, C) -> (B, T, C)."""
    return x * (1 + scale.unsqueeze(1)) + shift.unsqueeze(1)


class SqueezeExcite(nn.Module):
    """Per-token gate: average over channels -> MLP over the T tokens -> sigmoid. (B, T, C) -> (B, T, C)."""

    def __init__(self, num_tokens: int, reduction: int):
        super().__init__()
        hidden = max(1, num_tokens // reduction)
        self.mlp = nn.Sequential(nn.Linear(num_tokens, hidden), nn.ReLU(), nn.Linear(hidden, num_tokens), nn.Sigmoid())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.mlp(x.mean(dim=-1)).unsqueeze(-1)  # (B, T, 1) gate


class SETransformerBlock(nn.Module):
    """x: (B, T, C) latent tokens, c: (B, cond_dim) condition embedding -> (B, T, C).

    cross_attention: an extra AdaLN-Zero sublayer between self-attention and MLP where the tokens
    attend to `memory` (B, P, C) (local point-cloud tokens), or (1, P, C) shared by every row (one
    problem's seeds: its keys and values are projected once, `_cross_shared`); off, the block is the paper's.
    """

    def __init__(self, dim: int, cond_dim: int, num_heads: int, mlp_ratio: float, num_tokens: int, se_reduction: int,
                 cross_attention: bool = False):
        super().__init__()
        self.cross = None
        if cross_attention:
            self.norm_x = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
            self.cross = nn.MultiheadAttention(dim, num_heads, batch_first=True)
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.attn = nn.MultiheadAttention(dim, num_heads, batch_first=True)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        hidden = int(dim * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, dim))
        self.se = SqueezeExcite(num_tokens, se_reduction)
        self.ada = nn.Sequential(nn.SiLU(), nn.Linear(cond_dim, (9 if cross_attention else 6) * dim))
        nn.init.zeros_(self.ada[1].weight)
        nn.init.zeros_(self.ada[1].bias)

    def forward(self, x: torch.Tensor, c: torch.Tensor, memory: torch.Tensor | None = None) -> torch.Tensor:
        mods = self.ada(c).chunk(9 if self.cross is not None else 6, dim=-1)  # 6 or 9 x (B, C)
        shift_a, scale_a, gate_a, shift_m, scale_m, gate_m = mods[:6]
        h = modulate(self.norm1(x), shift_a, scale_a)
        x = x + gate_a.unsqueeze(1) * self.attn(h, h, h, need_weights=False)[0]
        if self.cross is not None:
            shift_x, scale_x, gate_x = mods[6:]
            h = modulate(self.norm_x(x), shift_x, scale_x)
            if len(memory) == 1 and len(h) > 1:
                x = x + gate_x.unsqueeze(1) * self._cross_shared(h, memory)
            else:
                x = x + gate_x.unsqueeze(1) * self.cross(h, memory, memory, need_weights=False)[0]
        h = modulate(self.norm2(x), shift_m, scale_m)
        return x + gate_m.unsqueeze(1) * self.se(self.mlp(h))

    def _cross_shared(self, h: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        """`self.cross(h, memory, memory)` for queries h (B, T, C) and one memory (1, P, C) shared by the B
        rows: nn.MultiheadAttention's own weights and arithmetic (no dropout at sampling), the keys and
        values projected once instead of B times (about a third of an fm forward of 10 seeds)."""
        mha = self.cross
        B, T, C = h.shape
        H = mha.num_heads
        w, b = mha.in_proj_weight, mha.in_proj_bias
        q = F.linear(h, w[:C], b[:C]).view(B, T, H, C // H).transpose(1, 2)  # (B, H, T, d)
        k, v = F.linear(memory, w[C:], b[C:]).chunk(2, dim=-1)  # (1, P, C) each
        P = memory.shape[1]
        k = k.reshape(1, P, H, C // H).transpose(1, 2).expand(B, -1, -1, -1)  # (B, H, P, d)
        v = v.reshape(1, P, H, C // H).transpose(1, 2).expand(B, -1, -1, -1)
        o = F.scaled_dot_product_attention(q, k, v)  # (B, H, T, d)
        return mha.out_proj(o.transpose(1, 2).reshape(B, T, C))


class FinalLayer(nn.Module):
    """AdaLN (shift, scale) + linear head: (B, T, C) -> (B, T, out_dim); zero-initialized (DiT)."""

    def __init__(self, dim: int, cond_dim: int, out_dim: int):
        super().__init__()
        self.norm = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.ada = nn.Sequential(nn.SiLU(), nn.Linear(cond_dim, 2 * dim))
        self.head = nn.Linear(dim, out_dim)
        for lin in (self.ada[1], self.head):
            nn.init.zeros_(lin.weight)
            nn.init.zeros_(lin.bias)

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        shift, scale = self.ada(c).chunk(2, dim=-1)
        return self.head(modulate(self.norm(x), shift, scale))
