"""The UR5e object: limits, forward kinematics, the sphere model and the collision capsules.

`load_ur5e()` is the stable entry point later stages use. numpy in -> numpy out, torch in -> torch
out (on the input's device and dtype, differentiable).
"""

from __future__ import annotations

import functools

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import sys

import numpy as np

from fmlog.robot import geometry as g
from fmlog.robot.kinematics import dh_frames, dh_frames_np, points_in_base
from fmlog.robot.spheres import fit_sphere_model


@dataclass(frozen=True)
class UR5e:
    """Kinematic and collision model of a UR5e (DH base convention, base_link at the origin)."""

    joint_names: tuple[str, ...] = g.JOINT_NAMES
    link_names: tuple[str, ...] = g.LINK_NAMES
    joint_limits: np.ndarray = field(default_factory=lambda: g.JOINT_LIMITS_RAD.copy())  # (6, 2) [rad]
    velocity_limit: np.ndarray = field(default_factory=lambda: g.VELOCITY_LIMIT_RAD_S.copy())  # (6,) [rad/s]
    acceleration_limit: np.ndarray = field(default_factory=lambda: g.ACCELERATION_LIMIT_RAD_S2.copy())
    jerk_limit: np.ndarray = field(default_factory=lambda: g.JERK_LIMIT_RAD_S3.copy())
    capsules: tuple[g.Capsule, ...] = g.CAPSULES
    self_collision_pairs: tuple[tuple[int, int], ...] = g.SELF_COLLISION_PAIRS
    obstacle_links: tuple[int, ...] = g.OBSTACLE_LINKS
    sphere_link_index: np.ndarray = field(default=None)  # (K,) int64
    sphere_centre_link_m: np.ndarray = field(default=None)  # (K, 3)
    sphere_radius_m: np.ndarray = field(default=None)  # (K,)

    def __post_init__(self):
        if self.sphere_link_index is None:
            idx, centres, radii = fit_sphere_model()
            object.__setattr__(self, "sphere_link_index", idx)
            object.__setattr__(self, "sphere_centre_link_m", centres)
            object.__setattr__(self, "sphere_radius_m", radii)

    @property
    def dof(self) -> int:
        return 6

    @property
    def num_spheres(self) -> int:
        return int(self.sphere_link_index.shape[0])

    @property
    def urdf_path(self) -> Path:
        """Path of the shipped URDF (same frames as `link_poses`, see `fmlog.robot.urdf`)."""
        return Path(str(resources.files("fmlog.robot") / "ur5e.urdf"))

    def link_poses(self, q):
        """T_base_link of the DH frames. q: (..., 6) [rad] -> (..., 7, 4, 4); index 6 is tool0.

        torch in, torch out (differentiable); anything else is computed in numpy (float64)."""
        return dh_frames(q) if _is_tensor(q) else dh_frames_np(q)

    def fk(self, q):
        """T_base_tool0. q: (..., 6) [rad] -> (..., 4, 4)."""
        return self.link_poses(q)[..., 6, :, :]

    def tool_positions(self, q):
        """tool0 positions (end-effector paths). q: (..., 6) [rad] -> (..., 3) [m]; numpy in float64."""
        return self.fk(q if _is_tensor(q) else np.asarray(q, dtype=np.float64))[..., :3, 3]

    def spheres(self, q):
        """Sphere model in the base frame. q: (..., 6) [rad] -> (..., K, 4): centre xyz [m], radius [m]."""
        import torch

        qt, back = _to_torch(q)
        T = dh_frames(qt)
        idx = torch.as_tensor(self.sphere_link_index, device=qt.device)
        c = torch.as_tensor(self.sphere_centre_link_m, dtype=qt.dtype, device=qt.device)
        centres = points_in_base(T, idx, c)
        r = torch.as_tensor(self.sphere_radius_m, dtype=qt.dtype, device=qt.device)
        return back(torch.cat([centres, r.expand(centres.shape[:-1]).unsqueeze(-1)], dim=-1))

    def within_limits(self, q: np.ndarray, tol_rad: float = 1e-9) -> np.ndarray:
        """(..., 6) -> (...,) bool: every joint inside its position limits."""
        q = np.asarray(q)
        return np.all((q >= self.joint_limits[:, 0] - tol_rad) & (q <= self.joint_limits[:, 1] + tol_rad), axis=-1)


def _is_tensor(q) -> bool:
    """q is a torch tensor (without importing torch: numpy-only users, like the recording writer, never load it)."""
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(q, torch.Tensor)


def _to_torch(q):
    import torch

    if isinstance(q, torch.Tensor):
        return q, lambda t: t
    arr = np.asarray(q, dtype=np.float64)
    return torch.from_numpy(arr), lambda t: t.detach().numpy()


@functools.cache
def load_ur5e() -> UR5e:
    """The UR5e model (cached; immutable)."""
    return UR5e()
