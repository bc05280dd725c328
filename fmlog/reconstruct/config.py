"""Configuration of the reconstruction stage (`fmlog.reconstruct`).

Default grid, stated once: cubic 3 cm voxels, 64 x 64 x 40, corner (-0.96, -0.96, -0.06) m, i.e.
x, y in [-0.96, 0.96] m and z in [-0.06, 1.14] m (the UR5e reaches 0.85 m; the table top is z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError

METHODS = ("carve", "extrude")
SDF_METHODS = ("edt", "raycast")
MESH_METHODS = ("tsdf", "voxels", "none")
ROBOT_BODIES = ("spheres", "capsules")


@dataclass(frozen=True)
class ReconstructConfig:
    """Obstacle reconstruction settings.

    method "carve" (default): occupancy is a band of band_m behind each observed obstacle point (on
    its view ray, from surface_offset_m), minus every voxel that some camera's rays prove free (the
    voxel lies in front of the measured depth, or a pixel saw nothing, over its whole image
    footprint) and minus the robot's own volume at the configurations it is known to occupy (its
    spheres grown by robot_clearance_m). method "extrude": the band alone (the older reconstruction,
    band_m deep, nothing carved).
    sdf_method "edt": signed Euclidean distance transform of the occupancy (scipy);
    "raycast": open3d RaycastingScene.compute_signed_distance on the occupancy's voxel-surface mesh.
    mesh_method "tsdf": open3d TSDF integration of the obstacle-labelled depth (mesh_voxel_m voxels,
    truncation mesh_trunc_m, depth up to mesh_depth_max_m), cleaned with trimesh (merged vertices, no degenerate faces, components
    under min_component_faces dropped); "voxels": the occupancy's closed voxel surface; "none".
    mesh_thread: build the "tsdf" mesh on a second thread while this one computes the SDF (scipy's
    distance transform releases the GIL; the occupancy's many small numpy calls would fight the mesh
    for it, so they run first). The optimizer never reads the mesh, so this takes most of its cost off
    the perception time.
    shadow_fill_m: "carve" only: occupied voxels grow up to this far (a voxel per step, 6-connected) into the
    space the robot hides from a view (`carve.robot_shadow`) and no view proves free: an obstacle seen on
    both sides of the arm, or beside it, continues behind it. 0 (default) grows nothing.
    unknown_space: the field also carries what no camera saw (`fmlog.field.UnknownSpace`: signed
    distances to the never-seen voxels and to those behind the robot's silhouette, on a grid
    unknown_stride times coarser), which the optimizer's soft "unknown" cost reads.
    """

    voxel_m: float = 0.03
    origin_m: tuple[float, float, float] = (-0.96, -0.96, -0.06)
    shape: tuple[int, int, int] = (64, 64, 40)
    method: str = "carve"
    band_m: float = 0.1
    surface_offset_m: float = 0.015  # the band starts this far behind each seen point (half a voxel)
    robot_clearance_m: float = 0.03  # the robot's spheres are cleared this much beyond their radius (one voxel)
    # at the goals (configurations the camera does not see the robot at, so no stray robot points to cover):
    # None = robot_clearance_m; `reconstruct` applies it to every robot configuration after the first
    goal_clearance_m: float | None = None
    # the robot's body freed at its known configurations: "spheres" (the optimizer's sphere model, which
    # overshoots the capsules) or "capsules" (the checker's capsules), each grown by the clearances above
    robot_body: str = "spheres"
    robot_shadow_m: float = 0.0  # "carve" only: space up to this far behind the robot as a camera sees it is occupied
    shadow_fill_m: float = 0.0  # "carve" only: observed obstacles continue this far into the robot's shadow
    sdf_method: str = "edt"
    mesh_method: str = "tsdf"
    mesh_voxel_m: float = 0.03
    mesh_trunc_m: float = 0.06
    mesh_depth_max_m: float = 5.0  # "tsdf": obstacle depth beyond this is not integrated (open3d's depth_max)
    min_component_faces: int = 20
    min_points: int = 1
    mesh_thread: bool = True
    unknown_space: bool = False  # also hand the optimizer the never-seen space (`fmlog.reconstruct.unknown`)
    unknown_stride: int = 2  # its grid is this many times coarser than the occupancy's

    def __post_init__(self):
        if not 0.001 <= self.voxel_m <= 0.5:
            raise ConfigError(f"ReconstructConfig.voxel_m={self.voxel_m}: allowed [0.001, 0.5] m")
        if len(self.origin_m) != 3 or len(self.shape) != 3 or min(self.shape) < 2:
            raise ConfigError(f"ReconstructConfig origin_m={self.origin_m}, shape={self.shape}: need 3 values, sides >= 2")
        for name, allowed in (("method", METHODS), ("sdf_method", SDF_METHODS), ("mesh_method", MESH_METHODS),
                              ("robot_body", ROBOT_BODIES)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"ReconstructConfig.{name}={getattr(self, name)!r}: allowed {allowed}")
        if not 0.0 <= self.band_m <= 1.0:
            raise ConfigError(f"ReconstructConfig.band_m={self.band_m}: allowed [0, 1] m")
        if not 0.0 <= self.surface_offset_m <= self.voxel_m:
            raise ConfigError(f"ReconstructConfig.surface_offset_m={self.surface_offset_m}: allowed [0, voxel_m]")
        if not 0.0 <= self.robot_shadow_m <= 1.0:
            raise ConfigError(f"ReconstructConfig.robot_shadow_m={self.robot_shadow_m}: allowed [0, 1] m")
        if not 0.0 <= self.shadow_fill_m <= 0.5:
            raise ConfigError(f"ReconstructConfig.shadow_fill_m={self.shadow_fill_m}: allowed [0, 0.5] m")
        if not 0.0 <= self.robot_clearance_m <= 0.1:
            raise ConfigError(f"ReconstructConfig.robot_clearance_m={self.robot_clearance_m}: allowed [0, 0.1] m")
        g = self.goal_clearance_m
        if g is not None and (isinstance(g, bool) or not isinstance(g, (int, float)) or not 0.0 <= g <= 0.1):
            raise ConfigError(f"ReconstructConfig.goal_clearance_m={g!r}: allowed None (= robot_clearance_m) or [0, 0.1] m")
        if not 0.002 <= self.mesh_voxel_m <= 0.1 or not self.mesh_voxel_m <= self.mesh_trunc_m <= 0.5:
            raise ConfigError(f"ReconstructConfig mesh_voxel_m={self.mesh_voxel_m}, mesh_trunc_m={self.mesh_trunc_m}: "
                              "allowed 0.002 <= mesh_voxel_m <= 0.1 and mesh_voxel_m <= mesh_trunc_m <= 0.5 [m]")
        if not 0.1 <= self.mesh_depth_max_m <= 100.0:
            raise ConfigError(f"ReconstructConfig.mesh_depth_max_m={self.mesh_depth_max_m}: allowed [0.1, 100] m")
        if isinstance(self.unknown_stride, bool) or not isinstance(self.unknown_stride, int) or not 1 <= self.unknown_stride <= 4:
            raise ConfigError(f"ReconstructConfig.unknown_stride={self.unknown_stride!r}: allowed an integer in 1..4")
        if self.min_points < 1 or self.min_component_faces < 0:
            raise ConfigError(f"ReconstructConfig min_points={self.min_points}, min_component_faces="
                              f"{self.min_component_faces}: need min_points >= 1, min_component_faces >= 0")

    @property
    def upper_m(self) -> tuple[float, float, float]:
        """Far corner of the grid [m]."""
        return tuple(o + n * self.voxel_m for o, n in zip(self.origin_m, self.shape))
