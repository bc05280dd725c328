"""Configuration of the batched trajectory optimizer (frozen, validated on construction)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from fmlog.errors import ConfigError

from fmlog.scene.types import TRAJECTORY_DT_S  # the project's step (= fmlog.check.DEFAULT_DT_S), 0.05 s


@dataclass(frozen=True)
class OptimizeConfig:
    """Cost weights, phases and budget of `optimize`.

    The iteration budget counts optimizer iterations: the first min(iterations, particle_iterations)
    are particle (MPPI) steps, the rest batched L-BFGS steps. The schedule never depends on the
    budget, so the state after iteration i of a long run equals the result of budget i.
    """

    iterations: int = 25
    dt_s: float = TRAJECTORY_DT_S
    # Time parametrisation: number of cubic B-spline control points (start included); 0 = every waypoint.
    num_control_points: int = 16
    # Cost weights (terms are dimensionless; derivatives are divided by their limits).
    goal_weight: float = 1000.0  # per rad^2 of terminal error
    velocity_weight: float = 0.5
    acceleration_weight: float = 2.0
    jerk_weight: float = 0.2
    collision_weight: float = 2000.0  # per sphere, averaged over waypoints
    self_collision_weight: float = 2000.0
    limit_weight: float = 1000.0
    activation_distance_m: float = 0.03  # cost starts this far from obstacle surfaces
    # Soft cost of spheres in space no camera saw (a field's `unknown_space`; none on the true primitives),
    # like the collision term with these weights; hidden_weight adds where the robot's silhouette hid it.
    unknown_weight: float = 0.0
    hidden_weight: float = 0.0
    self_activation_distance_m: float = 0.01
    # Collision is evaluated on every n-th waypoint (and the last: 33 of 128, cuRobo's horizon), and over
    # the motion between them (swept: the ball around each segment's midpoint covering both ends), as
    # the checker tests it. The feasibility estimate always checks every waypoint.
    collision_time_stride: int = 4
    swept_collision: bool = True
    # Self-collision on every n-th of those configurations.
    self_collision_every: int = 2
    # Slack of the own feasibility estimate [m]. It judges the capsules on the checker's configurations by a
    # bound below their true clearance, so 0 keeps it conservative (before issue 28: 0.02 on the sphere model).
    feasibility_tolerance_m: float = 0.0
    limit_margin: float = 0.05  # derivative limits are enforced at (1 - margin) * limit
    position_margin_rad: float = 0.01
    # Particle (MPPI) phase.
    particle_iterations: int = 3
    particles: int = 8  # per seed, the current mean included
    particle_noise_rad: float = 0.3
    particle_noise_knots: int = 6
    particle_temperature: float = 0.3  # relative to the spread of the particles' costs
    particle_time_stride: int = 8  # collision of particles is evaluated on every n-th waypoint
    # Batched L-BFGS, one evaluation per iteration: each seed tries its own step length (Armijo); a
    # rejected length shrinks for the next iteration, an accepted one grows back towards 1.
    lbfgs_history: int = 8
    line_search_steps: int = 4  # lengths 1, shrink, ..., shrink^(n-1); past the last the memory is reset
    line_search_shrink: float = 0.3
    armijo_c1: float = 1e-4
    initial_step_rad: float = 0.05  # largest joint step of a first (steepest-descent) step
    max_step_rad: float = 0.5  # largest control-point change of any step
    # Feasibility estimate and bookkeeping.
    goal_tolerance_rad: float = 0.01
    record_stride: int = 1  # keep every n-th iteration in `history` (costs always; q if record_trajectories)
    record_trajectories: bool = False
    snapshot_iterations: tuple[int, ...] = (5, 25)
    # Iterates kept for the best-iterate choice (those below the budget; the last state always counts):
    # each seed returns the last one its own estimate calls feasible (`fmlog.optimize.best`).
    best_check_iterations: tuple[int, ...] = (0, 5, 10, 25, 50, 75)
    # torch.compile the cost and the estimate's bounds (inductor; `fmlog.optimize.compiled`) on a voxel field:
    # ~2x per evaluation on CPU after a warm-up of 45-60 s (10-15 s from inductor's disk cache); eager where no
    # compiler runs, and on fields whose shapes change per problem (the true primitives).
    compile: bool = False
    device: str = "cpu"  # "cpu", "cuda", "cuda:N" or "auto"
    dtype: str = "float32"

    def __post_init__(self):
        ints = ("iterations", "particle_iterations", "lbfgs_history", "line_search_steps", "record_stride",
                "particles", "particle_noise_knots", "particle_time_stride", "num_control_points",
                "collision_time_stride", "self_collision_every")
        for name in ints:
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ConfigError(f"OptimizeConfig.{name} must be a non-negative int, got {v!r}")
        for name in ("lbfgs_history", "line_search_steps", "record_stride", "particles", "particle_time_stride",
                     "particle_noise_knots", "collision_time_stride", "self_collision_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"OptimizeConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.num_control_points and self.num_control_points < 4:
            raise ConfigError(f"OptimizeConfig.num_control_points must be 0 or >= 4, got {self.num_control_points}")
        for name in ("dt_s", "activation_distance_m", "self_activation_distance_m", "particle_temperature",
                     "initial_step_rad", "max_step_rad", "goal_tolerance_rad"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"OptimizeConfig.{name} must be a positive number, got {v!r}")
        for name in ("unknown_weight", "hidden_weight"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= self.collision_weight):
                raise ConfigError(f"OptimizeConfig.{name} must be in [0, collision_weight = {self.collision_weight}] "
                                  f"(never-seen space costs less than an obstacle), got {v!r}")
        if not isinstance(self.compile, bool):
            raise ConfigError(f"OptimizeConfig.compile must be true or false, got {self.compile!r}")
        if not 0.0 < self.line_search_shrink < 1.0:
            raise ConfigError(f"OptimizeConfig.line_search_shrink must be in (0, 1), got {self.line_search_shrink}")
        if not (math.isfinite(self.feasibility_tolerance_m) and self.feasibility_tolerance_m >= 0):
            raise ConfigError(f"OptimizeConfig.feasibility_tolerance_m must be >= 0, got {self.feasibility_tolerance_m}")
        if not 0.0 <= self.limit_margin < 1.0:
            raise ConfigError(f"OptimizeConfig.limit_margin must be in [0, 1), got {self.limit_margin}")
        if self.dtype not in ("float32", "float64"):
            raise ConfigError(f"OptimizeConfig.dtype must be 'float32' or 'float64', got {self.dtype!r}")
        if not (isinstance(self.device, str) and (self.device in ("cpu", "auto") or self.device.startswith("cuda"))):
            raise ConfigError(f"OptimizeConfig.device must be 'cpu', 'cuda[:N]' or 'auto', got {self.device!r}")
        for name in ("snapshot_iterations", "best_check_iterations"):
            its = getattr(self, name)
            if not isinstance(its, (tuple, list)) or any(isinstance(i, bool) or not isinstance(i, int) or i < 0 for i in its):
                raise ConfigError(f"OptimizeConfig.{name} must be a tuple of non-negative ints (iterations), got {its!r}")

    def torch_device(self) -> torch.device:
        """The resolved device ("auto" -> cuda when available, else cpu; `fmlog.device`)."""
        from fmlog.device import resolve_device

        return resolve_device(self.device, "OptimizeConfig.device")

    def torch_dtype(self) -> torch.dtype:
        return torch.float32 if self.dtype == "float32" else torch.float64
