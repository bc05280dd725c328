"""Batched UR5e forward kinematics from the DH table: torch (differentiable) and numpy (fast single calls).

Kept apart from the object API in `model.py`. The torch functions work on any device/dtype the
input has; the numpy one serves per-configuration callers (the expert's OMPL validity checks),
where torch's per-op overhead dominates. Both build T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
from the same entries (`_dh_entries`) and chain 3x4 [R | t] blocks (`_chain_3x4`).
The torch functions import torch when called, so numpy-only users (the recording writer process,
`fmlog.record.writer_process`) never load it.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot.geometry import DH_A_M, DH_ALPHA_RAD, DH_D_M

# The DH table as Python floats for the torch path: a tensor made from them is a constant that
# torch.compile can trace (a numpy module constant breaks dynamo's guards).
_DH_TABLE = tuple(tuple(float(v) for v in col) for col in (DH_A_M, DH_D_M, np.cos(DH_ALPHA_RAD), np.sin(DH_ALPHA_RAD)))


def _dh_entries(ct, st, ca, sa, a, d, zero) -> tuple:
    """The 12 entries of the 3x4 [R | t] of T_{i-1,i}, row-major, from cos/sin of q and alpha."""
    return (ct, -st * ca, st * sa, a * ct,
            st, ct * ca, -ct * sa, a * st,
            zero, sa + zero, ca + zero, d + zero)


def _chain_3x4(A, eye, stack):
    """Link transforms A (..., 6, 3, 4) -> frames (..., 7, 3, 4): F_0 = eye, F_i = F_{i-1} A_i."""
    frames = [eye, A[..., 0, :, :]]
    for i in range(1, 6):
        prev = frames[-1]
        nxt = prev[..., :3] @ A[..., i, :, :]  # (..., 3, 4): [R R_i | R t_i]
        nxt[..., 3] += prev[..., 3]
        frames.append(nxt)
    return stack(frames, -3)


def dh_link_transforms_3x4(q: torch.Tensor) -> torch.Tensor:
    """Per-joint DH transforms without the constant last row. q: (..., 6) [rad] -> (..., 6, 3, 4)."""
    import torch

    a, d, ca, sa = torch.tensor(_DH_TABLE, dtype=q.dtype, device=q.device).unbind(0)  # (6,) each
    entries = _dh_entries(torch.cos(q), torch.sin(q), ca, sa, a, d, torch.zeros_like(q))
    return torch.stack(entries, dim=-1).view(*q.shape, 3, 4)


def _homogeneous(T_3x4: torch.Tensor) -> torch.Tensor:
    """(..., 3, 4) -> (..., 4, 4) with the last row (0, 0, 0, 1)."""
    import torch

    bottom = torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=T_3x4.dtype, device=T_3x4.device)
    return torch.cat([T_3x4, bottom.expand(*T_3x4.shape[:-2], 1, 4)], dim=-2)


def _chain_3x4_fused(A: torch.Tensor) -> torch.Tensor:
    """`_chain_3x4` with each 3x3 by 3x4 product written as broadcast multiply and sum, for torch.compile:
    inductor fuses these into its loops, where it leaves a batched matmul of tiny matrices as ~100 us
    library calls (eager, the batched matmul is the faster form)."""
    import torch

    frames = [torch.eye(3, 4, dtype=A.dtype, device=A.device).expand(*A.shape[:-3], 3, 4), A[..., 0, :, :]]
    for i in range(1, 6):
        prev = frames[-1]
        nxt = (prev[..., :3].unsqueeze(-1) * A[..., i, :, :].unsqueeze(-3)).sum(-2)  # (..., 3, 4)
        frames.append(torch.cat([nxt[..., :3], (nxt[..., 3] + prev[..., 3]).unsqueeze(-1)], -1))
    return torch.stack(frames, -3)


def frames_3x4(q: torch.Tensor) -> torch.Tensor:
    """T_base_link without the constant last row. q: (..., 6) [rad] -> (..., 7, 3, 4), index 0 = base_link."""
    import torch

    if torch.compiler.is_compiling():
        return _chain_3x4_fused(dh_link_transforms_3x4(q))
    eye = torch.eye(3, 4, dtype=q.dtype, device=q.device).expand(*q.shape[:-1], 3, 4)
    return _chain_3x4(dh_link_transforms_3x4(q), eye, torch.stack)


def dh_frames(q: torch.Tensor) -> torch.Tensor:
    """Poses of every DH frame in the base frame.

    q: (..., 6) [rad]  ->  T_base_link: (..., 7, 4, 4), index 0 = base_link, 6 = tool0 (F_6).
    """
    return _homogeneous(frames_3x4(q))


def dh_frames_np(q: np.ndarray) -> np.ndarray:
    """numpy `dh_frames`: (M, 6) [rad] -> (M, 7, 4, 4) T_base_link."""
    q = np.asarray(q, dtype=np.float64)
    entries = _dh_entries(np.cos(q), np.sin(q), np.cos(DH_ALPHA_RAD), np.sin(DH_ALPHA_RAD), DH_A_M, DH_D_M,
                          np.zeros_like(q))
    A = np.stack(entries, axis=-1).reshape(*q.shape, 3, 4)
    F = _chain_3x4(A, np.broadcast_to(np.eye(3, 4), (*q.shape[:-1], 3, 4)), lambda xs, axis: np.stack(xs, axis=axis))
    out = np.zeros((*F.shape[:-2], 4, 4))
    out[..., :3, :] = F
    out[..., 3, 3] = 1.0
    return out


def points_in_base(T_base_link: torch.Tensor, link_index: torch.Tensor, p_link_m: torch.Tensor) -> torch.Tensor:
    """Map K points fixed to links into the base frame.

    T_base_link: (..., L, 4, 4); link_index: (K,) long; p_link_m: (K, 3) [m]  ->  (..., K, 3) [m].
    """
    import torch

    T = T_base_link[..., link_index, :, :]  # (..., K, 4, 4)
    return (T[..., :3, :3] @ p_link_m.unsqueeze(-1)).squeeze(-1) + T[..., :3, 3]


def tool_jacobian(T_base_link: torch.Tensor) -> torch.Tensor:
    """Geometric Jacobian of tool0 in the base frame from the DH frames (joint i turns about z of F_{i-1}).

    T_base_link: (..., 7, 4, 4) from `dh_frames` (or (..., 7, 3, 4))  ->  (..., 6, 6), rows
    (v [m/rad], w [rad/rad]), columns the joints; the same layout as pytorch-kinematics' `jacobian_tensor`.
    """
    import torch

    z = T_base_link[..., :6, :3, 2]  # (..., 6, 3) joint axes
    p = T_base_link[..., :6, :3, 3]  # (..., 6, 3) joint origins
    p_tool = T_base_link[..., 6:7, :3, 3]  # (..., 1, 3)
    v = torch.linalg.cross(z, p_tool - p, dim=-1)
    return torch.cat([v, z], dim=-1).transpose(-1, -2)
