"""The initializer contract: `SeedCondition` in, `SeedResult` out, `make_initializer(name)` to get one.

Sits between perception (a labelled cloud in the robot base frame, start and goal) and the
batched optimizer, which takes the seeds (S, T, D) [rad]. The names and how each is built are in
`fmlog.seed.registry` (`linear`, `linear-batch`, `transformer`, `transformer-batch`, `fm-K`).
Learned ones read their checkpoint folder (default: inside this package).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from fmlog.errors import ConfigError, PlanningError

CHECKPOINT_ROOT = Path(__file__).parent / "checkpoints"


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


def resolve_device(device: str) -> torch.device:
    """'auto' -> cuda if available else cpu; anything else must be a valid torch device string."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        return torch.device(device)
    except (RuntimeError, TypeError) as err:
        raise ConfigError(f"device={device!r} is not a torch device; use 'cpu', 'cuda', 'cuda:N' or 'auto'") from err


def checkpoint_folder(kind: str, checkpoint_dir: str | Path | None) -> Path:
    """Accept either the checkpoint folder itself or a root holding `fm/` and `transformer/`."""
    root = CHECKPOINT_ROOT if checkpoint_dir is None else Path(checkpoint_dir)
    return root if (root / "checkpoint.json").is_file() else root / kind


def make_initializer(name: str, checkpoint_dir: str | Path | None = None, device: str = "cpu") -> Initializer:
    """The initializer called `name`; ConfigError listing valid names, CheckpointError if weights are missing."""
    from fmlog.seed.checkpoint import load_checkpoint
    from fmlog.seed.initializers import LearnedInitializer, LinearInitializer
    from fmlog.seed.registry import initializer_spec

    spec = initializer_spec(name)
    dev = resolve_device(device)
    if spec.checkpoint is None:
        return LinearInitializer(spec.name, replicate=spec.replicate)
    ckpt = load_checkpoint(checkpoint_folder(spec.checkpoint, checkpoint_dir), expect_kind=spec.checkpoint, device=str(dev))
    return LearnedInitializer(spec.name, ckpt.model, ckpt.normalizer, num_steps=spec.num_steps, replicate=spec.replicate,
                              codec=ckpt.codec, guidance=spec.guidance)
