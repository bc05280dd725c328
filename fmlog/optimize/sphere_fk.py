"""Sphere centres of the UR5e with a hand-derived backward (the optimizer's hot kernel).

Forward: the DH chain of `fmlog.robot.kinematics` without autograd. Backward: for a revolute joint j
turning about the z axis z_{j-1} of frame F_{j-1} through its origin o_{j-1}, a point p on a link
beyond j moves as dp/dq_j = z_{j-1} x (p - o_{j-1}), so for upstream gradients g_k

    dL/dq_j = z_{j-1} . ( sum_k p_k x g_k  -  o_{j-1} x sum_k g_k ),   k over spheres with link >= j.

Both sums are one matmul with a fixed (K, 6) "sphere is beyond joint j" matrix. `forward` returns
the centres and a tape; `backward(tape, g)` maps a gradient on the centres to one on q. The cost
calls both directly (no autograd graph).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from fmlog.robot.kinematics import frames_3x4


class LinkPoints:
    """Fixed points given in their links' frames, mapped to the base frame by one matmul: every point in
    every frame ((..., 21, 4) x (4, N)), then each point's own link's rows taken. 2.5-4.5x faster on CPU
    than a (3, 3) x (3,) product per point and configuration (`benchmarks/bench_optimize.py --only kernels`).
    Layout: (..., N, 3), or (..., 3, N) with `coordinate_major` (the sphere model's)."""

    def __init__(self, link: torch.Tensor, x_link: torch.Tensor, coordinate_major: bool = False):
        N = link.shape[0]
        ones = torch.ones(N, 1, dtype=x_link.dtype, device=x_link.device)
        self.homog = torch.cat([x_link, ones], 1).t().contiguous()  # (4, N)
        rows = link[:, None] * 3 + torch.arange(3, device=link.device)  # (N, 3): the rows of point n's frame
        take = rows * N + torch.arange(N, device=link.device)[:, None]  # flat index of (row, n) in (21, N)
        self.take = (take.t() if coordinate_major else take).reshape(-1)
        self.out_shape = (3, N) if coordinate_major else (N, 3)

    def in_base(self, F: torch.Tensor) -> torch.Tensor:
        """Frames F (..., 7, 3, 4) -> the points in the base frame (..., N, 3) (or (..., 3, N)) [m]."""
        lead = F.shape[:-3]
        prod = F.reshape(*lead, 21, 4) @ self.homog  # (..., 21, N): every point in every frame
        return prod.reshape(*lead, -1).index_select(-1, self.take).view(*lead, *self.out_shape)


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
            self._cache[key] = (LinkPoints(link, centre, coordinate_major=True), radius, beyond)
        return self._cache[key]

    def forward(self, q: torch.Tensor) -> tuple[torch.Tensor, FkTape]:
        """q: (..., 6) [rad] -> sphere centres (..., 3, K) [m] (coordinate-major) and the tape for `backward`."""
        points = self.tensors(q.device, q.dtype)[0]
        T = frames_3x4(q.detach())  # (..., 7, 3, 4)
        p = points.in_base(T)  # (..., 3, K)
        return p, FkTape(T[..., :6, :, 2].transpose(-1, -2), T[..., :6, :, 3].transpose(-1, -2), p)

    def backward(self, tape: FkTape, g: torch.Tensor) -> torch.Tensor:
        """Gradient g (..., 3, K) on the centres -> gradient (..., 6) on q."""
        beyond = self.tensors(g.device, g.dtype)[2]
        a = cross3(tape.p, g) @ beyond  # (..., 3, 6): sum over spheres beyond joint j
        gs = g @ beyond  # (..., 3, 6)
        return (tape.z * (a - cross3(tape.o, gs))).sum(-2)

    def radii(self, device, dtype) -> torch.Tensor:
        """(K,) [m]."""
        return self.tensors(device, dtype)[1]


def cross3(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Cross product along dim -2 of (..., 3, N) tensors (several times faster than linalg.cross there)."""
    a0, a1, a2 = a.unbind(-2)
    b0, b1, b2 = b.unbind(-2)
    return torch.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -2)
