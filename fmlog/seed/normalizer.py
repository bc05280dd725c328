"""Per-joint normalization of trajectories and configurations (stored inside every checkpoint).

Sits between the data (`TrainingSet`, `SeedCondition`) and the seed networks: networks see
(q - mean) / std, samples are mapped back to radians on the way out.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from fmlog.errors import CheckpointError


@dataclass(frozen=True)
class JointNormalizer:
    """mean_rad, std_rad: (D,) float32 per-joint statistics over every waypoint of the training set,
    or (K, D) per token and joint (`fit(..., per_token=True)`)."""

    mean_rad: torch.Tensor
    std_rad: torch.Tensor

    @classmethod
    def fit(cls, trajectories_rad: torch.Tensor, min_std_rad: float = 1e-3, per_token: bool = False) -> "JointNormalizer":
        """trajectories_rad: (M, T, D) [rad] -> statistics over M*T waypoints, or over M per token."""
        if per_token:
            x = trajectories_rad.double()  # (M, T, D)
            return cls(x.mean(0).float(), x.std(0).clamp_min(min_std_rad).float())
        flat = trajectories_rad.reshape(-1, trajectories_rad.shape[-1]).double()  # (M*T, D)
        return cls(flat.mean(0).float(), flat.std(0).clamp_min(min_std_rad).float())

    def normalize(self, q_rad: torch.Tensor) -> torch.Tensor:
        """q_rad: (..., D) [rad] -> (..., D) unitless."""
        return (q_rad - self.mean_rad.to(q_rad)) / self.std_rad.to(q_rad)

    def denormalize(self, z: torch.Tensor) -> torch.Tensor:
        """z: (..., D) unitless -> (..., D) [rad]."""
        return z * self.std_rad.to(z) + self.mean_rad.to(z)

    def to_dict(self) -> dict:
        return {"mean_rad": self.mean_rad.tolist(), "std_rad": self.std_rad.tolist()}

    @classmethod
    def from_dict(cls, d: dict, source: str = "checkpoint") -> "JointNormalizer":
        if not isinstance(d, dict):
            raise CheckpointError(f"{source}: field 'normalizer' must be an object with mean_rad, std_rad lists")
        try:
            mean, std = torch.tensor(d["mean_rad"], dtype=torch.float32), torch.tensor(d["std_rad"], dtype=torch.float32)
        except (KeyError, TypeError, ValueError) as err:
            raise CheckpointError(f"{source}: field 'normalizer' is malformed ({err}); needs mean_rad, std_rad lists") from err
        if mean.shape != std.shape or mean.ndim not in (1, 2) or bool((std <= 0).any()) \
                or not bool(torch.isfinite(mean).all()) or not bool(torch.isfinite(std).all()):
            raise CheckpointError(f"{source}: field 'normalizer' has bad shapes {tuple(mean.shape)}/{tuple(std.shape)}, "
                                  f"std <= 0 or a non-finite value")
        return cls(mean, std)
