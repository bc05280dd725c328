"""Sphere centres of the UR5e with a hand-derived backward (the optimizer's hot kernel).

Forward: the DH chain of `fmlog.robot.kinematics` without autograd. Backward: for a revolute joint j
turning about the z axis z_{j-1} of frame F_{j-1} through its origin o_{j-1}, a point p on a link
beyond j moves as dp/dq_j = z_{j-1} x (p - o_{j-1}), so for upstream gradients g_k

    dL/dq_j = z_{j-1} . ( sum_k p_k x g_k  -  o_{j-1} x sum_k g_k ),   k over spheres with link >= j.

Both sums are one matmul with a fixed (K, 6) "sphere is beyond joint j" matrix. `forward` returns
the centres and a tape; `backward(tape, g)` maps a gradient on the centres to one on q. The cost
calls both directly (no autograd graph); `centres_xyz` wraps them as an autograd function.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from fmlog.robot.geometry import DH_A_M, DH_ALPHA_RAD, DH_D_M


@dataclass
class FkTape:
    """What the backward needs: joint axes z (..., 3, 6), joint origins o (..., 3, 6), centres p (..., 3, K)."""

    z: torch.Tensor
    o: torch.Tensor
    p: torch.Tensor


class SphereKinematics:
    """Per device/dtype tensors of a robot's sphere model. centres(q): (..., D) -> (..., K, 3) [m]."""

    def __init__(self, robot):
        self.robot = robot
        self._cache: dict[tuple, tuple[torch.Tensor, ...]] = {}

    def tensors(self, device, dtype):
        key = (str(device), dtype)
        if key not in self._cache:
            link = torch.as_tensor(self.robot.sphere_link_index, device=device)
            centre = torch.as_tensor(self.robot.sphere_centre_link_m, dtype=dtype, device=device)
            radius = torch.as_tensor(self.robot.sphere_radius_m, dtype=dtype, device=device)
            joints = torch.arange(1, 7, device=device)
            beyond = (link.unsqueeze(-1) >= joints).to(dtype)  # (K, 6)
            K = link.shape[0]
            homog = torch.cat([centre, torch.ones(K, 1, dtype=dtype, device=device)], 1).t().contiguous()  # (4, K)
            # Flat index of (row 3*link_k + c, column k) in the (7*3, K) product of frames and centres.
            take = (link[None, :] * 3 + torch.arange(3, device=device)[:, None]) * K + torch.arange(K, device=device)  # (3, K)
            self._cache[key] = (homog, take.reshape(-1), radius, beyond)
        return self._cache[key]

    def forward(self, q: torch.Tensor) -> tuple[torch.Tensor, FkTape]:
        """q: (..., 6) [rad] -> sphere centres (..., 3, K) [m] (coordinate-major) and the tape for `backward`."""
        homog, take, _, _ = self.tensors(q.device, q.dtype)
        T = frames_3x4(q.detach())  # (..., 7, 3, 4)
        K = homog.shape[1]
        lead = q.shape[:-1]
        prod = T.reshape(*lead, 21, 4) @ homog  # (..., 21, K): every centre in every frame
        p = prod.reshape(*lead, 21 * K).index_select(-1, take).reshape(*lead, 3, K)
        return p, FkTape(T[..., :6, :, 2].transpose(-1, -2), T[..., :6, :, 3].transpose(-1, -2), p)

    def backward(self, tape: FkTape, g: torch.Tensor) -> torch.Tensor:
        """Gradient g (..., 3, K) on the centres -> gradient (..., 6) on q."""
        beyond = self.tensors(g.device, g.dtype)[3]
        a = cross3(tape.p, g) @ beyond  # (..., 3, 6): sum over spheres beyond joint j
        gs = g @ beyond  # (..., 3, 6)
        return (tape.z * (a - cross3(tape.o, gs))).sum(-2)

    def centres(self, q: torch.Tensor) -> torch.Tensor:
        """q: (..., 6) [rad] -> sphere centres (..., K, 3) [m] in base_link, differentiable in q."""
        return _SphereCentres.apply(q, self).transpose(-1, -2)

    def centres_xyz(self, q: torch.Tensor) -> torch.Tensor:
        """q: (..., 6) [rad] -> sphere centres (..., 3, K) [m] (coordinate-major: the fast layout)."""
        return _SphereCentres.apply(q, self)

    def radii(self, device, dtype) -> torch.Tensor:
        """(K,) [m]."""
        return self.tensors(device, dtype)[2]


def cross3(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Cross product along dim -2 of (..., 3, N) tensors (several times faster than linalg.cross there)."""
    a0, a1, a2 = a.unbind(-2)
    b0, b1, b2 = b.unbind(-2)
    return torch.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -2)


def dh_link_transforms_3x4(q: torch.Tensor) -> torch.Tensor:
    """`dh_link_transforms` without the constant last row, built in one stack: q (..., 6) -> (..., 6, 3, 4)."""
    d = torch.as_tensor(DH_D_M, dtype=q.dtype, device=q.device)
    a = torch.as_tensor(DH_A_M, dtype=q.dtype, device=q.device)
    alpha = torch.as_tensor(DH_ALPHA_RAD, dtype=q.dtype, device=q.device)
    ct, st = torch.cos(q), torch.sin(q)
    ca, sa = torch.cos(alpha), torch.sin(alpha)
    zero = torch.zeros_like(q)
    rows = (ct, -st * ca, st * sa, a * ct,
            st, ct * ca, -ct * sa, a * st,
            zero, sa.expand_as(q), ca.expand_as(q), d.expand_as(q))
    return torch.stack(rows, dim=-1).view(*q.shape, 3, 4)


def frames_3x4(q: torch.Tensor) -> torch.Tensor:
    """T_base_link without the constant last row. q: (..., 6) [rad] -> (..., 7, 3, 4), index 0 = base_link."""
    A = dh_link_transforms_3x4(q)  # (..., 6, 3, 4)
    eye = torch.eye(3, 4, dtype=q.dtype, device=q.device).expand(*q.shape[:-1], 3, 4)
    frames = [eye, A[..., 0, :, :]]
    for i in range(1, 6):
        prev = frames[-1]
        nxt = prev[..., :3] @ A[..., i, :, :]  # (..., 3, 4): [R R_i | R t_i]
        nxt[..., 3] += prev[..., 3]
        frames.append(nxt)
    return torch.stack(frames, dim=-3)


class _SphereCentres(torch.autograd.Function):
    @staticmethod
    def forward(ctx, q, kin: SphereKinematics):
        p, tape = kin.forward(q)
        ctx.kin, ctx.tape = kin, tape
        return p

    @staticmethod
    def backward(ctx, g):
        return ctx.kin.backward(ctx.tape, g), None
