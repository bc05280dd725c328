"""What `optimize` returns: every optimized seed, its cost terms, feasibility, history and snapshots."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch


@dataclass
class IterRecord:
    """The state after one iteration (0 = the seeds). cost (S,); terms name -> (S,); q (S, T, D) [rad] or None."""

    iteration: int
    phase: str  # "seed", "particle" or "lbfgs"
    cost: torch.Tensor
    terms: dict[str, torch.Tensor]
    q: torch.Tensor | None = None


@dataclass
class Snapshot:
    """Full state at a chosen iteration, identical to the final state of a run with that budget."""

    iteration: int
    trajectories_rad: torch.Tensor  # (S, T, D)
    cost: torch.Tensor  # (S,)
    terms: dict[str, torch.Tensor]
    feasible: torch.Tensor  # (S,) bool
    elapsed_s: float = 0.0  # optimizer wall time from its start to this iteration (bookkeeping excluded)


@dataclass
class OptimizeResult:
    """trajectories_rad: (S, T, D) [rad]; cost (S,); terms name -> (S,); feasibility name -> (S,)."""

    trajectories_rad: torch.Tensor
    cost: torch.Tensor
    terms: dict[str, torch.Tensor]
    feasibility: dict[str, torch.Tensor]
    best_index: int
    iterations: int
    evaluations: int  # batched cost evaluations (line-search retries on a subset count as one)
    time_s: float
    particle_time_s: float
    lbfgs_time_s: float
    history: list[IterRecord] = field(default_factory=list)
    snapshots: dict[int, Snapshot] = field(default_factory=dict)

    @property
    def feasible(self) -> torch.Tensor:
        """(S,) bool: the optimizer's own estimate (sphere model, limits, goal tolerance)."""
        return self.feasibility["feasible"]

    @property
    def best_trajectory_rad(self) -> torch.Tensor:
        """(T, D) [rad] the lowest-cost feasible seed (lowest cost overall when none is feasible)."""
        return self.trajectories_rad[self.best_index]

    def summary(self) -> dict[str, float | int | bool | str]:
        b = self.best_index
        out: dict[str, float | int | bool | str] = {
            "num_seeds": int(self.cost.shape[0]),
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "particle_time_s": self.particle_time_s,
            "lbfgs_time_s": self.lbfgs_time_s,
            "best_index": b,
            "best_cost": float(self.cost[b]),
            "best_feasible": bool(self.feasible[b]),
            "num_feasible": int(self.feasible.sum()),
            "min_cost": float(self.cost.min()),
        }
        for k, v in self.terms.items():
            out[f"best_{k}"] = float(v[b])
        out["best_min_distance_m"] = float(self.feasibility["min_distance_m"][b])
        return out
