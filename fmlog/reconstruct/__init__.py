"""Obstacle reconstruction (`reconstruct`): the cameras' evidence -> occupancy, surface mesh, VoxelSdf.

Data flow: segment -> **reconstruct** -> optimize (its collision field).
`reconstruct([ObservedView(depth_m, K, T_base_cam, obstacle_xyz_m)], ReconstructConfig(), robot_q_rad)`
-> `ReconstructResult` (occupancy, `trimesh.Trimesh` mesh, `VoxelSdf`); `export_mesh` writes the
mesh as PLY; `score_reconstruction` / `volume_score` measure occupancy against the true primitives.
"""

from fmlog.reconstruct.config import MESH_METHODS, METHODS, SDF_METHODS, ReconstructConfig  # noqa: F401
from fmlog.reconstruct.mesh import export_mesh, load_mesh  # noqa: F401
from fmlog.reconstruct.metrics import VolumeScore, score_reconstruction, true_sdf_grid, volume_score  # noqa: F401
from fmlog.reconstruct.reconstruct import ReconstructResult, reconstruct  # noqa: F401
from fmlog.reconstruct.views import ObservedView  # noqa: F401
