"""What one camera tells the reconstruction: its depth image, its pose and its obstacle points.

The depth image proves space free (every ray is empty up to its measured depth; a pixel without a
return is empty all along); the obstacle-labelled points (from `segment`) say where obstacle
surfaces are. Both are in the robot base frame; cameras are OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmlog.errors import PerceptionError


@dataclass(frozen=True)
class ObservedView:
    """depth_m (H, W) [m] along the optical axis (inf / NaN / <= 0: no return); K (3, 3) [px];
    T_base_cam (4, 4); obstacle_xyz_m (M, 3) [m] base frame (non-finite rows are ignored); name for messages."""

    depth_m: np.ndarray
    K: np.ndarray
    T_base_cam: np.ndarray
    obstacle_xyz_m: np.ndarray
    name: str = "camera"

    def __post_init__(self):
        def bad(what: str) -> PerceptionError:
            return PerceptionError(f"reconstruct({self.name}): {what}")

        depth = np.asarray(self.depth_m, dtype=np.float32)
        K = np.asarray(self.K, dtype=np.float64)
        T = np.asarray(self.T_base_cam, dtype=np.float64)
        xyz = np.asarray(self.obstacle_xyz_m, dtype=np.float64)
        if depth.ndim != 2 or depth.size == 0:
            raise bad(f"depth_m shape {depth.shape}: expected non-empty (H, W)")
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise bad(f"K shape {K.shape}: expected finite (3, 3) intrinsics with fx, fy > 0")
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise bad(f"T_base_cam shape {T.shape}: expected finite (4, 4)")
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise bad(f"obstacle_xyz_m shape {xyz.shape}: expected (M, 3)")
        object.__setattr__(self, "depth_m", depth)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "T_base_cam", T)
        object.__setattr__(self, "obstacle_xyz_m", xyz[np.all(np.isfinite(xyz), axis=1)])

    @property
    def eye_m(self) -> np.ndarray:
        """(3,) camera centre [m]."""
        return self.T_base_cam[:3, 3]

    def project(self, xyz_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points (P, 3) [m] -> pixel column u (P,) int64, row v (P,) int64, depth z (P,) [m] (z <= 0: behind).

        Pixel (u, v)'s ray passes through image coordinate (u, v) (the convention of
        `fmlog.segment.backproject`), so a point belongs to the nearest integer coordinate."""
        p = (np.asarray(xyz_m) - self.eye_m) @ self.T_base_cam[:3, :3]  # (P, 3) camera frame
        z = p[:, 2]
        zs = np.where(z > 1e-6, z, 1e-6)
        u = np.rint(self.K[0, 0] * p[:, 0] / zs + self.K[0, 2]).astype(np.int64)
        v = np.rint(self.K[1, 1] * p[:, 1] / zs + self.K[1, 2]).astype(np.int64)
        return u, v, z

    def obstacle_depth(self) -> np.ndarray:
        """(H, W) float32 [m]: the depth image keeping only obstacle-labelled pixels (0 elsewhere),
        rebuilt by projecting the obstacle points back into this camera (nearest point per pixel)."""
        H, W = self.depth_m.shape
        out = np.full(H * W, np.inf, dtype=np.float32)
        u, v, z = self.project(self.obstacle_xyz_m)
        ok = (z > 0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
        np.minimum.at(out, v[ok] * W + u[ok], z[ok].astype(np.float32))
        out[~np.isfinite(out)] = 0.0
        return out.reshape(H, W)
