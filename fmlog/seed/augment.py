"""Rotation augmentation about the base z axis: the one symmetry a UR5e scene has exactly.

Sits in `train.make_batch`, between the training set and the networks. The shoulder-pan joint
(joint 0) turns the whole arm about the base z axis, and the base itself is round, so a scene
turned by phi about z, with phi added to joint 0 of the start, the goal and every waypoint, is the
same problem: the same distances between every robot link and every obstacle, the same verdict
(`tests/seed/test_augment.py` checks it with the ground-truth checker). phi is drawn per sample
inside the interval that keeps joint 0 of the whole trajectory within its limits.
"""

from __future__ import annotations

import math

import torch

from fmlog.robot.geometry import JOINT_LIMITS_RAD


def rotate_points_z(points: torch.Tensor, phi_rad: torch.Tensor) -> torch.Tensor:
    """points: (B, N, 4) [xyz m + label], phi_rad: (B,) -> (B, N, 4) turned by phi about the base z axis."""
    c, s = torch.cos(phi_rad)[:, None], torch.sin(phi_rad)[:, None]  # (B, 1)
    x, y = points[..., 0], points[..., 1]
    return torch.stack([c * x - s * y, s * x + c * y, points[..., 2], points[..., 3]], dim=-1)


def sample_phi(q_rad: torch.Tensor, generator: torch.Generator | None, max_abs_rad: float = math.pi) -> torch.Tensor:
    """q_rad: (B, T, D) trajectories -> phi (B,) uniform in [-max_abs, max_abs] intersected with the
    shifts that keep joint 0 of every waypoint within its limits."""
    lo_lim, hi_lim = float(JOINT_LIMITS_RAD[0][0]), float(JOINT_LIMITS_RAD[0][1])
    q0 = q_rad[..., 0]  # (B, T)
    lo = torch.clamp(lo_lim - q0.amin(dim=1), min=-max_abs_rad)
    hi = torch.clamp(hi_lim - q0.amax(dim=1), max=max_abs_rad)
    u = torch.rand(q_rad.shape[0], generator=generator, device=q_rad.device, dtype=q_rad.dtype)
    return torch.where(hi > lo, lo + u * (hi - lo), torch.zeros_like(u))


def shift_joint0(q_rad: torch.Tensor, phi_rad: torch.Tensor) -> torch.Tensor:
    """q_rad: (B, ..., D), phi_rad: (B,) -> q with phi added to joint 0 (shoulder pan)."""
    out = q_rad.clone()
    out[..., 0] = out[..., 0] + phi_rad.view(-1, *([1] * (q_rad.ndim - 2)))
    return out
