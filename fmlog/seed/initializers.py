"""The concrete initializers behind `make_initializer`: linear interpolation and the two learned ones.

Sits between `SeedCondition` and the optimizer; each `sample` times itself (condition encoding
included) and returns a `SeedResult` (S, T, D) [rad] whose waypoint 0 is exactly the start.
"""

from __future__ import annotations

import time

import torch

from fmlog.errors import PlanningError
from fmlog.robot.geometry import JOINT_LIMITS_RAD
from fmlog.seed.cloud import strided_subsample
from fmlog.seed.config import HORIZON
from fmlog.seed.interface import SeedCondition, SeedResult, check_num_seeds
from fmlog.seed.normalizer import JointNormalizer
from fmlog.seed.solver import euler_sample


def linear_trajectory(start_rad: torch.Tensor, goal_rad: torch.Tensor, horizon: int = HORIZON) -> torch.Tensor:
    """start_rad, goal_rad: (D,) [rad] -> (T, D) [rad], evenly spaced from start to goal."""
    s = torch.linspace(0.0, 1.0, horizon, dtype=torch.float64).unsqueeze(-1)  # (T, 1)
    q = (1 - s) * start_rad.double() + s * goal_rad.double()
    q[0], q[-1] = start_rad.double(), goal_rad.double()
    return q.float()


class LinearInitializer:
    """`linear` (S = 1 always) and `linear-batch` (the same seed replicated S times)."""

    def __init__(self, name: str, replicate: bool):
        self.name, self.replicate = name, replicate

    def sample(self, cond: SeedCondition, num_seeds: int = 1, generator: torch.Generator | None = None) -> SeedResult:
        s = check_num_seeds(num_seeds) if self.replicate else 1
        t0 = time.perf_counter()
        q = linear_trajectory(cond.start_rad, cond.goal_rad).unsqueeze(0).expand(s, -1, -1).contiguous()
        return SeedResult(q, time.perf_counter() - t0, self.name)


class LearnedInitializer:
    """`fm-K` (num_steps=K, S diverse seeds) or `transformer[-batch]` (num_steps=None, deterministic)."""

    def __init__(self, name: str, model: torch.nn.Module, normalizer: JointNormalizer, num_steps: int | None, replicate: bool):
        self.name, self.model, self.normalizer = name, model.eval(), normalizer
        self.num_steps, self.replicate = num_steps, replicate
        self.device = next(model.parameters()).device
        self.limits = torch.as_tensor(JOINT_LIMITS_RAD, dtype=torch.float32, device=self.device)  # (D, 2)

    def sample(self, cond: SeedCondition, num_seeds: int = 1, generator: torch.Generator | None = None) -> SeedResult:
        s = check_num_seeds(num_seeds) if self.replicate else 1
        if self.num_steps is not None and generator is None:
            raise PlanningError(f"{self.name} draws random seeds; pass a torch.Generator (explicit randomness)")
        cfg, dev = self.model.cfg, self.device
        t0 = time.perf_counter()
        with torch.inference_mode():
            pts = strided_subsample(cond.points, cfg.num_points).to(dev).unsqueeze(0)  # (1, n, 4)
            start = self.normalizer.normalize(cond.start_rad.to(dev)).unsqueeze(0)  # (1, D)
            goal = self.normalizer.normalize(cond.goal_rad.to(dev)).unsqueeze(0)
            enc = self.model.encode(pts, start, goal)
            if self.num_steps is None:
                z = self.model(cond=enc).expand(s, -1, -1)  # (S, T, D)
            else:
                x0 = torch.randn((s, cfg.horizon, cfg.dof), generator=generator, device=generator.device).to(dev)
                z = euler_sample(self.model, x0, self.num_steps, enc.repeat(s))
            q = self.normalizer.denormalize(z)
            q = torch.maximum(torch.minimum(q, self.limits[:, 1]), self.limits[:, 0]).clone()
            q[:, 0] = cond.start_rad.to(dev)
            if dev.type == "cuda":
                torch.cuda.synchronize(dev)
        return SeedResult(q.float(), time.perf_counter() - t0, self.name)
