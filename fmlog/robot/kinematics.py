"""Batched, differentiable UR5e forward kinematics in torch (hand-written DH kernel).

Kept apart from the object API in `model.py`. Works on any device/dtype the input has.
"""

from __future__ import annotations

import torch

from fmlog.robot.geometry import DH_A_M, DH_ALPHA_RAD, DH_D_M


def dh_link_transforms(q: torch.Tensor) -> torch.Tensor:
    """Per-joint DH transforms.

    q: (..., 6) [rad]  ->  (..., 6, 4, 4): T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
    """
    d = torch.as_tensor(DH_D_M, dtype=q.dtype, device=q.device)
    a = torch.as_tensor(DH_A_M, dtype=q.dtype, device=q.device)
    alpha = torch.as_tensor(DH_ALPHA_RAD, dtype=q.dtype, device=q.device)
    ct, st = torch.cos(q), torch.sin(q)
    ca, sa = torch.cos(alpha).expand_as(q), torch.sin(alpha).expand_as(q)
    zero, one = torch.zeros_like(q), torch.ones_like(q)
    rows = (
        (ct, -st * ca, st * sa, a * ct),
        (st, ct * ca, -ct * sa, a * st),
        (zero, sa, ca, d.expand_as(q)),
        (zero, zero, zero, one),
    )
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def dh_frames(q: torch.Tensor) -> torch.Tensor:
    """Poses of every DH frame in the base frame.

    q: (..., 6) [rad]  ->  T_base_link: (..., 7, 4, 4), index 0 = base_link, 6 = tool0 (F_6).
    """
    A = dh_link_transforms(q)  # (..., 6, 4, 4)
    eye = torch.eye(4, dtype=q.dtype, device=q.device).expand(*q.shape[:-1], 4, 4)
    frames = [eye]
    T = eye
    for i in range(6):
        T = T @ A[..., i, :, :]
        frames.append(T)
    return torch.stack(frames, dim=-3)


def points_in_base(T_base_link: torch.Tensor, link_index: torch.Tensor, p_link_m: torch.Tensor) -> torch.Tensor:
    """Map K points fixed to links into the base frame.

    T_base_link: (..., L, 4, 4); link_index: (K,) long; p_link_m: (K, 3) [m]  ->  (..., K, 3) [m].
    """
    T = T_base_link[..., link_index, :, :]  # (..., K, 4, 4)
    return (T[..., :3, :3] @ p_link_m.unsqueeze(-1)).squeeze(-1) + T[..., :3, 3]
