"""The initializer contract: `SeedCondition` in, `SeedResult` out (`fmlog.seed.factory.make_initializer(name)` builds one).

Sits between perception (a labelled cloud in the robot base frame, start and goal) and the
batched optimizer, which takes the seeds (S, T, D) [rad]. The names and how each is built are in
`fmlog.seed.registry` (`linear`, `linear-batch`, `transformer`, `transformer-batch`, `fm-K`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from fmlog.errors import PlanningError

def _as_tensor(name: str, value, shape_tail: tuple[int, ...], ndim: int) -> torch.Tensor:
    if not isinstance(value, (np.ndarray, torch.Tensor)):
        raise PlanningError(f"SeedCondition.{name} must be a numpy array or torch tensor, got {type(value).__name__}")
    # A copy: arrays read from a recording are read-only views, and the condition must not alias them.
    t = torch.tensor(value, dtype=torch.float32) if isinstance(value, np.ndarray) else value.detach().cpu().float()
    if t.ndim != ndim or tuple(t.shape[ndim - len(shape_tail):]) != shape_tail:
        want = "(N, 4)" if ndim == 2 else f"{shape_tail}"
        raise PlanningError(f"SeedCondition.{name} has shape {tuple(t.shape)}; expected {want}")
    if not bool(torch.isfinite(t).all()):
        raise PlanningError(f"SeedCondition.{name} contains NaN or inf values; all entries must be finite")
    return t


@dataclass(frozen=True)
class SeedCondition:
    """One planning problem as the initializers see it (converted to CPU float32 torch on creation).

    start_rad, goal_rad: (D=6,) [rad]; points: (N, 4) float32, xyz [m] in base_link + label
    (1 robot, 0 obstacle).
    """

    start_rad: torch.Tensor
    goal_rad: torch.Tensor
    points: torch.Tensor

    def __post_init__(self):
        object.__setattr__(self, "start_rad", _as_tensor("start_rad", self.start_rad, (6,), 1))
        object.__setattr__(self, "goal_rad", _as_tensor("goal_rad", self.goal_rad, (6,), 1))
        pts = _as_tensor("points", self.points, (4,), 2)
        if pts.shape[0] == 0:
            raise PlanningError("SeedCondition.points is empty; need at least one labelled point (N >= 1, 4)")
        labels = pts[:, 3]
        if not bool(((labels == 0) | (labels == 1)).all()):
            bad = labels[(labels != 0) & (labels != 1)][0].item()
            raise PlanningError(f"SeedCondition.points[:, 3] holds label {bad}; allowed: 0 (obstacle), 1 (robot)")
        object.__setattr__(self, "points", pts)


@dataclass(frozen=True)
class SeedResult:
    """trajectories_rad: (S, T, D) float32 [rad]; time_s: wall time of `sample`; name: the initializer."""

    trajectories_rad: torch.Tensor
    time_s: float
    name: str

    def summary(self) -> dict[str, float | int | bool | str]:
        q = self.trajectories_rad
        spread = float(q.std(dim=0).mean()) if q.shape[0] > 1 else 0.0
        return {"init": self.name, "num_seeds": int(q.shape[0]), "horizon": int(q.shape[1]),
                "time_s": float(self.time_s), "spread_rad": spread}


@runtime_checkable
class Initializer(Protocol):
    """Draws seed trajectories for one problem."""

    name: str

    def sample(self, cond: SeedCondition, num_seeds: int, generator: torch.Generator | None = None) -> SeedResult:
        """-> SeedResult with (S, T, D) trajectories; waypoint 0 == cond.start_rad."""
        ...


def check_num_seeds(num_seeds) -> int:
    if not isinstance(num_seeds, (int, np.integer)) or isinstance(num_seeds, bool) or num_seeds < 1:
        raise PlanningError(f"num_seeds={num_seeds!r}; must be an int >= 1")
    return int(num_seeds)
