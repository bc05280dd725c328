"""What the seed networks generate: 128 waypoints, or the optimizer's 16 B-spline control points,
either absolute or as a residual from linear interpolation.

Sits between trajectories in radians and the networks' token sequences. `TrajectoryCodec.encode`
turns expert trajectories q (B, T, D) [rad] into the normalized training target x (B, K, D) with
K = T (waypoints) or K = C (control points); `decode` turns a generated x back into (B, T, D)
[rad] with waypoint 0 at the start and the last at the goal. The B-spline basis is the one the
optimizer uses (`fmlog.optimize.basis`, clamped cubic), so a control-point seed is smooth by
construction and lies exactly in the optimizer's search space. The target normalizer (per joint
over the K targets of the training set) lives in the checkpoint beside the joint normalizer.
"""

from __future__ import annotations

import functools

import numpy as np
import torch

from fmlog.errors import ConfigError
from fmlog.seed.normalizer import JointNormalizer

REPRESENTATIONS = ("waypoints", "bspline")


@functools.cache
def _basis(horizon: int, num_control_points: int) -> tuple[np.ndarray, np.ndarray]:
    from fmlog.optimize.basis import bspline_basis

    B = bspline_basis(horizon, num_control_points)  # (T, C)
    return B, np.linalg.pinv(B)  # (C, T) least-squares fit


def linear_path(start_rad: torch.Tensor, goal_rad: torch.Tensor, horizon: int) -> torch.Tensor:
    """start_rad, goal_rad: (B, D) -> (B, T, D) [rad], evenly spaced."""
    s = torch.linspace(0.0, 1.0, horizon, dtype=start_rad.dtype, device=start_rad.device)[None, :, None]
    return start_rad[:, None] + s * (goal_rad - start_rad)[:, None]


class TrajectoryCodec:
    """Trajectories (B, T, D) [rad] <-> generated objects (B, K, D) normalized; see the module doc.

    cfg: a ModelConfig (representation, residual, num_control_points, horizon); target: the
    normalizer of the targets (None before `fit`).
    """

    def __init__(self, cfg, target: JointNormalizer | None = None):
        if cfg.representation not in REPRESENTATIONS:
            raise ConfigError(f"ModelConfig.representation={cfg.representation!r}; allowed {REPRESENTATIONS}")
        self.kind, self.residual, self.horizon = cfg.representation, bool(cfg.residual), cfg.horizon
        self.per_token = bool(getattr(cfg, "per_token_target", False))
        self.num_tokens = cfg.num_tokens
        self.target = target
        if self.kind == "bspline":
            B, fit = _basis(cfg.horizon, cfg.num_control_points)
            self._B, self._fit = torch.from_numpy(B).float(), torch.from_numpy(fit).float()

    @property
    def smooth_by_construction(self) -> bool:
        """Control-point seeds need no low-pass: the spline is C2 whatever the points."""
        return self.kind == "bspline"

    def raw(self, q_rad: torch.Tensor, start_rad: torch.Tensor, goal_rad: torch.Tensor) -> torch.Tensor:
        """q_rad (B, T, D), start/goal (B, D) [rad] -> un-normalized target (B, K, D) [rad]."""
        y = q_rad - linear_path(start_rad, goal_rad, self.horizon) if self.residual else q_rad
        if self.kind == "bspline":
            y = torch.einsum("ct,btd->bcd", self._fit.to(y), y)  # (B, C, D) least-squares control points
        return y

    def fit(self, q_rad: torch.Tensor, start_rad: torch.Tensor, goal_rad: torch.Tensor) -> "TrajectoryCodec":
        """Fit the target normalizer on the training trajectories (M, T, D) [rad]; returns self."""
        self.target = JointNormalizer.fit(self.raw(q_rad.float(), start_rad.float(), goal_rad.float()),
                                          per_token=self.per_token)
        return self

    def encode(self, q_rad: torch.Tensor, start_rad: torch.Tensor, goal_rad: torch.Tensor) -> torch.Tensor:
        """-> normalized training target x (B, K, D)."""
        return self.target.normalize(self.raw(q_rad, start_rad, goal_rad))

    def decode(self, x: torch.Tensor, start_rad: torch.Tensor, goal_rad: torch.Tensor) -> torch.Tensor:
        """x (B, K, D) normalized, start/goal (B, D) [rad] -> q (B, T, D) [rad]. B-spline decoding pins
        the first and last control points (to the start / goal, or to zero residual), so the
        endpoints are exact; waypoint decoding leaves them to the caller's anchoring."""
        y = self.target.denormalize(x)
        if self.kind == "bspline":
            y = y.clone()
            if self.residual:
                y[:, 0], y[:, -1] = 0.0, 0.0
            else:
                y[:, 0], y[:, -1] = start_rad, goal_rad
            y = torch.einsum("tc,bcd->btd", self._B.to(y), y)  # (B, T, D)
        return y + linear_path(start_rad, goal_rad, self.horizon) if self.residual else y
