"""Reconstruction quality against the true primitives, on the reconstruction's voxel grid.

A voxel is *truly occupied* when its centre lies inside a primitive, and *really free* when its
centre is farther than half the voxel diagonal (0.87 voxel) from every primitive, i.e. the voxel
does not touch any obstacle. Surface voxels in between are neither (the reconstruction can only be
as sharp as its voxels); `false_volume_strict` counts them as free too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmlog.field import from_primitives_grid
from fmlog.reconstruct.config import ReconstructConfig


def true_sdf_grid(obstacles, config: ReconstructConfig) -> np.ndarray:
    """(X, Y, Z) float32 [m]: exact signed distance of the primitives at the voxel centres."""
    return from_primitives_grid(obstacles, config.origin_m, config.voxel_m, config.shape).sdf_m


@dataclass(frozen=True)
class VolumeScore:
    coverage: float  # share of truly occupied voxels that are reconstructed (NaN if none)
    false_volume: float  # share of reconstructed voxels that are really free (NaN if none reconstructed)
    false_volume_strict: float  # share of reconstructed voxels whose centre is outside every primitive
    true_voxels: int
    reconstructed_voxels: int

    def summary(self, prefix: str = "") -> dict[str, float | int]:
        return {f"{prefix}{k}": v for k, v in self.__dict__.items()}


def volume_score(reconstructed: np.ndarray, true_sdf_m: np.ndarray, voxel_m: float) -> VolumeScore:
    """Compare a (X, Y, Z) bool occupancy with the true signed distance on the same grid."""
    truth = true_sdf_m <= 0.0
    free = true_sdf_m > 0.5 * math.sqrt(3.0) * voxel_m
    n_true, n_rec = int(truth.sum()), int(reconstructed.sum())
    hit = int((truth & reconstructed).sum())
    nan = float("nan")
    return VolumeScore(
        hit / n_true if n_true else nan,
        int((free & reconstructed).sum()) / n_rec if n_rec else nan,
        (n_rec - hit) / n_rec if n_rec else nan,
        n_true,
        n_rec,
    )


def score_reconstruction(occupancy: np.ndarray, obstacles, config: ReconstructConfig) -> dict[str, float | int]:
    """Flat scores: all obstacles, and the obstacles without the table (coverage of objects only)."""
    sdf_all = true_sdf_grid(obstacles, config)
    out = volume_score(occupancy, sdf_all, config.voxel_m).summary()
    objects = [o for o in obstacles if o.name != "table"]
    if objects:
        sdf_obj = true_sdf_grid(objects, config)
        truth = sdf_obj <= 0.0
        out["object_coverage"] = float((truth & occupancy).sum() / truth.sum()) if truth.any() else float("nan")
        out["object_true_voxels"] = int(truth.sum())
    return out
