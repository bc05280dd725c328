"""Configuration of the reconstruction stage (`fmlog.reconstruct`).

Default grid, stated once: cubic 3 cm voxels, 64 x 64 x 40, corner (-0.96, -0.96, -0.06) m, i.e.
x, y in [-0.96, 0.96] m and z in [-0.06, 1.14] m (the UR5e reaches 0.85 m; the table top is z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError

METHODS = ("extrude",)
SDF_METHODS = ("edt", "raycast")


@dataclass(frozen=True)
class ReconstructConfig:
    """Obstacle reconstruction settings.

    method "extrude": every observed obstacle point marks the voxels on its view ray from
    surface_offset_m to extrude_m behind it (space just behind a seen surface is probably solid).
    sdf_method "edt": signed Euclidean distance transform of the occupancy (scipy);
    "raycast": open3d RaycastingScene.compute_signed_distance on the voxel-surface mesh.
    """

    voxel_m: float = 0.03
    origin_m: tuple[float, float, float] = (-0.96, -0.96, -0.06)
    shape: tuple[int, int, int] = (64, 64, 40)
    method: str = "extrude"
    extrude_m: float = 0.1
    surface_offset_m: float = 0.015  # extrusion starts this far behind each seen point (half a voxel)
    sdf_method: str = "edt"
    min_points: int = 1
    build_mesh: bool = True

    def __post_init__(self):
        if not 0.001 <= self.voxel_m <= 0.5:
            raise ConfigError(f"ReconstructConfig.voxel_m={self.voxel_m}: allowed [0.001, 0.5] m")
        if len(self.origin_m) != 3 or len(self.shape) != 3 or min(self.shape) < 2:
            raise ConfigError(f"ReconstructConfig origin_m={self.origin_m}, shape={self.shape}: need 3 values, sides >= 2")
        if self.method not in METHODS:
            raise ConfigError(f"ReconstructConfig.method={self.method!r}: allowed {METHODS}")
        if self.sdf_method not in SDF_METHODS:
            raise ConfigError(f"ReconstructConfig.sdf_method={self.sdf_method!r}: allowed {SDF_METHODS}")
        if not 0.0 <= self.extrude_m <= 1.0:
            raise ConfigError(f"ReconstructConfig.extrude_m={self.extrude_m}: allowed [0, 1] m")
        if not 0.0 <= self.surface_offset_m <= self.voxel_m:
            raise ConfigError(f"ReconstructConfig.surface_offset_m={self.surface_offset_m}: allowed [0, voxel_m]")
        if self.min_points < 1:
            raise ConfigError(f"ReconstructConfig.min_points={self.min_points}: need >= 1")

    @property
    def upper_m(self) -> tuple[float, float, float]:
        """Far corner of the grid [m]."""
        return tuple(o + n * self.voxel_m for o, n in zip(self.origin_m, self.shape))
