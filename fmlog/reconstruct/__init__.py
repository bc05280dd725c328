"""Obstacle reconstruction (`reconstruct`): one view's obstacle points -> occupancy, mesh, VoxelSdf.

Data flow: segment -> **reconstruct** -> optimize (its collision field).
`reconstruct(obstacle_xyz_m, T_base_cam, ReconstructConfig())` -> `ReconstructResult`;
`score_reconstruction` / `volume_score` measure it against the true primitives.
"""

from fmlog.reconstruct.config import METHODS, SDF_METHODS, ReconstructConfig  # noqa: F401
from fmlog.reconstruct.metrics import VolumeScore, score_reconstruction, true_sdf_grid, volume_score  # noqa: F401
from fmlog.reconstruct.reconstruct import ReconstructResult, reconstruct  # noqa: F401
