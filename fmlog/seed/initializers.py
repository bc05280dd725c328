"""The concrete initializers behind `make_initializer`: linear interpolation and the two learned ones.

Sits between `SeedCondition` and the optimizer; each `sample` times itself (condition encoding
included) and returns a `SeedResult` (S, T, D) [rad] whose waypoint 0 is exactly the start.
"""

from __future__ import annotations

import time

import torch

from fmlog.errors import PlanningError
from fmlog.robot.geometry import JOINT_LIMITS_RAD
from fmlog.scene.types import NUM_WAYPOINTS
from fmlog.seed.cloud import strided_subsample
from fmlog.seed.interface import SeedCondition, SeedResult, check_num_seeds
from fmlog.seed.normalizer import JointNormalizer
from fmlog.seed.solver import euler_sample


def linear_trajectory(start_rad: torch.Tensor, goal_rad: torch.Tensor, horizon: int = NUM_WAYPOINTS) -> torch.Tensor:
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


SMOOTHING_SIGMA_WAYPOINTS = 3.0  # of learned seeds; 0 disables (see smooth_in_time)


def smooth_in_time(q: torch.Tensor, sigma_waypoints: float) -> torch.Tensor:
    """Gaussian low-pass along T of the deviation from the straight line (endpoints kept).

    q: (S, T, D) [rad]. The networks predict every waypoint independently, so their output carries
    waypoint-to-waypoint noise that finite differences at dt = 0.05 s amplify into velocity,
    acceleration and jerk violations; a robot cannot execute that, so learned seeds are low-passed.
    """
    if sigma_waypoints <= 0:
        return q
    radius = int(3 * sigma_waypoints + 0.5)
    k = torch.arange(-radius, radius + 1, dtype=q.dtype, device=q.device)
    kernel = torch.exp(-0.5 * (k / sigma_waypoints) ** 2)
    kernel = (kernel / kernel.sum()).view(1, 1, -1)
    t = torch.linspace(0.0, 1.0, q.shape[1], dtype=q.dtype, device=q.device)[None, :, None]
    line = q[:, :1] + t * (q[:, -1:] - q[:, :1])
    dev = (q - line).transpose(1, 2).reshape(-1, 1, q.shape[1])  # (S*D, 1, T)
    # odd reflection about both ends keeps the deviation (and so the endpoints) exactly in place
    left, right = -dev[..., 1:radius + 1].flip(-1), -dev[..., -radius - 1:-1].flip(-1)
    dev = torch.nn.functional.conv1d(torch.cat([left, dev, right], dim=-1), kernel)
    return line + dev.reshape(q.shape[0], q.shape[2], q.shape[1]).transpose(1, 2)


def anchor_endpoints(q: torch.Tensor, start_rad: torch.Tensor, goal_rad: torch.Tensor) -> torch.Tensor:
    """Spread the network's endpoint errors smoothly over the trajectory.

    q: (S, T, D) [rad]; start_rad, goal_rad: (D,). Adds (1 - w) (start - q_0) + w (goal - q_{T-1}) with
    the minimum-jerk weight w(t) = 10 t^3 - 15 t^4 + 6 t^5, so waypoint 0 is the start, the last is
    the goal, and the correction adds no velocity or acceleration at either end.
    """
    t = torch.linspace(0.0, 1.0, q.shape[1], dtype=q.dtype, device=q.device)
    w = (10 * t**3 - 15 * t**4 + 6 * t**5)[None, :, None]  # (1, T, 1)
    return q + (1 - w) * (start_rad - q[:, :1]) + w * (goal_rad - q[:, -1:])


class LearnedInitializer:
    """`fm-K` (num_steps=K, S diverse seeds) or `transformer[-batch]` (num_steps=None, deterministic).

    codec: how the network's K tokens become (T, D) trajectories (`fmlog.seed.representation`);
    default: waypoints normalized by `normalizer` (what every checkpoint before the option was).
    """

    def __init__(self, name: str, model: torch.nn.Module, normalizer: JointNormalizer, num_steps: int | None, replicate: bool,
                 codec=None, guidance: float = 1.0):
        from fmlog.seed.representation import TrajectoryCodec

        if guidance != 1.0 and not getattr(model.cfg, "null_cloud", False):
            raise PlanningError(f"{name}: guidance weight {guidance} needs a network trained with cloud dropout "
                                "(`fmlog train --cloud-dropout 0.1`); this checkpoint has no 'no cloud' condition")
        self.guidance = float(guidance)
        self.name, self.model, self.normalizer = name, model.eval(), normalizer
        self.codec = codec if codec is not None else TrajectoryCodec(model.cfg, normalizer)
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
                x0 = torch.randn((s, cfg.num_tokens, cfg.dof), generator=generator, device=generator.device).to(dev)
                z = euler_sample(self._velocity(enc), x0, self.num_steps, enc.for_seeds(s))
            s_rad, g_rad = cond.start_rad.to(dev), cond.goal_rad.to(dev)
            q = self.codec.decode(z, s_rad.expand(z.shape[0], -1), g_rad.expand(z.shape[0], -1))  # (S, T, D)
            if not self.codec.smooth_by_construction:
                q = smooth_in_time(q, SMOOTHING_SIGMA_WAYPOINTS)
            q = anchor_endpoints(q, s_rad, g_rad)
            q = torch.maximum(torch.minimum(q, self.limits[:, 1]), self.limits[:, 0]).clone()
            q[:, 0] = cond.start_rad.to(dev)
            if dev.type == "cuda":
                torch.cuda.synchronize(dev)
        return SeedResult(q.float(), time.perf_counter() - t0, self.name)

    def _velocity(self, enc):
        """The FM velocity, or with guidance w != 1 the classifier-free guided one
        v_u + w (v_c - v_u), v_u conditioned on the learned "no cloud" embedding. enc: the problem's
        encoding (1, ...). The "no cloud" condition is built from it (`ConditionEncoder.without_cloud`:
        the same values as a second PointNet++ pass with the cloud dropped, bit for bit): fm-1 seeds in
        0.83x and fm-2 in 0.85x the time of that second pass (10 seeds, 2 threads, side by side). One
        forward of both branches (2S rows) was slower than two of S rows (0.98x / 1.04x), so it is two."""
        if self.guidance == 1.0:
            return self.model
        w = self.guidance
        enc_u = self.model.encoder.without_cloud(enc)

        def guided(x, t, cond):
            v_c = self.model(x=x, t=t, cond=cond)
            return (1 - w) * self.model(x=x, t=t, cond=enc_u.for_seeds(x.shape[0])) + w * v_c

        return guided
