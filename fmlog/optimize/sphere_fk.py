"""Sphere centres of the UR5e with a hand-derived backward (the optimizer's hot kernel).

Forward: the DH chain of `fmlog.robot.kinematics` without autograd. Backward: for a revolute joint j
turning about the z axis z_{j-1} of frame F_{j-1} through its origin o_{j-1}, a point p on a link
beyond j moves as dp/dq_j = z_{j-1} x (p - o_{j-1}), so for upstream gradients g_k

    dL/dq_j = z_{j-1} . ( sum_k p_k x g_k  -  o_{j-1} x sum_k g_k ),   k over spheres with link >= j.

Both sums are one matmul with a fixed (K, 6) "sphere is beyond joint j" matrix. This replaces
autograd through ~40 tiny matrix ops and is several times faster on CPU.
"""

from __future__ import annotations

import torch

from fmlog.robot.kinematics import dh_link_transforms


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
            self._cache[key] = (homog, take, radius, beyond)
        return self._cache[key]

    def centres(self, q: torch.Tensor) -> torch.Tensor:
        """q: (..., 6) [rad] -> sphere centres (..., K, 3) [m] in base_link, differentiable in q."""
        return _SphereCentres.apply(q, self).transpose(-1, -2)

    def centres_xyz(self, q: torch.Tensor) -> torch.Tensor:
        """q: (..., 6) [rad] -> sphere centres (..., 3, K) [m] (coordinate-major: the fast layout)."""
        return _SphereCentres.apply(q, self)

    def radii(self, device, dtype) -> torch.Tensor:
        """(K,) [m]."""
        return self.tensors(device, dtype)[2]


def frames_3x4(q: torch.Tensor) -> torch.Tensor:
    """T_base_link without the constant last row. q: (..., 6) [rad] -> (..., 7, 3, 4), index 0 = base_link."""
    A = dh_link_transforms(q)[..., :3, :]  # (..., 6, 3, 4)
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
        homog, take, _, beyond = kin.tensors(q.device, q.dtype)
        T = frames_3x4(q.detach())  # (..., 7, 3, 4)
        K = homog.shape[1]
        prod = T.reshape(*q.shape[:-1], 21, 4) @ homog  # (..., 21, K): every centre in every frame
        p = prod.reshape(*q.shape[:-1], 21 * K)[..., take]  # (..., 3, K)
        ctx.save_for_backward(T[..., :6, :, 2].transpose(-1, -2), T[..., :6, :, 3].transpose(-1, -2), p, beyond)
        return p

    @staticmethod
    def backward(ctx, g):
        z, o, p, beyond = ctx.saved_tensors  # (..., 3, 6), (..., 3, 6), (..., 3, K), (K, 6)
        pxg = torch.linalg.cross(p, g, dim=-2)  # (..., 3, K)
        a = pxg @ beyond  # (..., 3, 6): sum over spheres beyond joint j
        gs = g @ beyond  # (..., 3, 6)
        dq = (z * (a - torch.linalg.cross(o, gs, dim=-2))).sum(-2)  # (..., 6)
        return dq, None
