"""The configuration of one closed-loop session (`fmlog session`), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmlog.errors import ConfigError
from fmlog.optimize import OptimizeConfig
from fmlog.reconstruct import ReconstructConfig
from fmlog.render import RenderConfig
from fmlog.scene.types import TRAJECTORY_DT_S
from fmlog.seed.registry import INITIALIZER_NAMES, initializer_spec
from fmlog.segment import SegmentConfig

CLOCKS = ("lockstep", "realtime")
PREVIOUS = "previous"  # "previous plan only": the shifted remainder of the current plan, no new seeds
SESSION_INITS = (*INITIALIZER_NAMES, PREVIOUS)
MAX_NEW_SEEDS = 256


@dataclass(frozen=True)
class SessionConfig:
    """Everything a session depends on (recorded as its config.json; replay rebuilds it).

    init: the initializer of the new seeds (any of SESSION_INITS; "previous" = none beside the remainder,
        its first plan starts from the straight line). num_seeds: new seeds per replan, beside the one
        remainder of the current plan ("linear" gives 1 whatever this says).
    rate_hz: replanning rate; 1 / rate_hz must be a whole number of TRAJECTORY_DT_S waypoints (20, 10,
        6.67, 5, 4, 2.5, 2, 1 ... Hz). clock: "lockstep" (the world waits for the planner; deterministic)
        or "realtime" (the world moves while it plans: a plan is computed from the state one tick ahead
        and used only if it is ready by then, else it is a deadline miss).
    first_iterations / iterations: optimizer budget of the first plan / of every replan.
    duration_s: session length limit (None: the problem's motions.duration_s).
    blend_s: how long the previous command is blended into a new plan (2, 3 or 4 times that when a
        shorter blend would break a limit). A plan reaches the goal when the current one does (before
        the braking tail `motion.arrive` gave it); from rest it lasts at least min_plan_s and the time a
        min-jerk move to the goal needs at speed_fraction of the velocity limits.
    carry_attempt: a replan that is not taken while the robot holds still (no feasible plan, or one
        that breaks a limit where it leaves rest) hands its best optimized trajectory to the next tick's
        batch (beside the remainder and the new seeds), so the optimizer's iterations add up over the
        ticks of a hold instead of starting again each tick.
    goal_clearance_m: every tick's reconstruction frees the robot's volume at the goal this far beyond its
        spheres (at the current configuration: `reconstruct.robot_clearance_m`, which covers the robot
        points the self-filter leaves; the camera never sees the robot at the goal).
    goal_clearance_max_m: when the first tick's perception puts the optimizer's spheres at the goal
        inside the perceived surface (`loop.goal_sphere_clearance_m` < 0; a goal millimetres from a wall
        is inside the reconstruction's surface error), the goal's clearance grows by 1 cm at a time up to this, and the
        session keeps the first that frees it (a goal that only a larger one frees is planned for anyway:
        no plan could ever be feasible with the goal in collision). Decided at t = 0 only, so a hand that
        later reaches to the goal is never erased by it.
    limit_margin: a command is executed only within (1 - limit_margin) of the velocity, acceleration
        and jerk limits. goal_tol_rad: the goal is reached when the robot is this close on every joint.
    """

    init: str = "fm-2"
    num_seeds: int = 6
    rate_hz: float = 5.0
    clock: str = "lockstep"
    first_iterations: int = 25
    iterations: int = 10
    duration_s: float | None = None
    blend_s: float = 0.4
    min_plan_s: float = 2.0
    speed_fraction: float = 0.4
    goal_clearance_m: float = 0.01
    goal_clearance_max_m: float = 0.03
    carry_attempt: bool = True
    limit_margin: float = 0.02
    goal_tol_rad: float = 0.01
    run_seed: int = 0
    checkpoint_dir: str | None = None
    device: str = "cpu"
    render: RenderConfig = RenderConfig(width=160, height=120, num_cameras=1)
    segment: SegmentConfig = SegmentConfig()
    reconstruct: ReconstructConfig = ReconstructConfig()
    optimize: OptimizeConfig = OptimizeConfig()

    def __post_init__(self):
        if self.init != PREVIOUS:
            try:
                initializer_spec(self.init)
            except ConfigError as err:
                raise ConfigError(f"SessionConfig.init: {err}; or {PREVIOUS!r}", field="SessionConfig.init") from None
        if self.clock not in CLOCKS:
            raise ConfigError(f"SessionConfig.clock = {self.clock!r}: allowed {', '.join(CLOCKS)}", field="SessionConfig.clock")
        _int(self, "num_seeds", 0, MAX_NEW_SEEDS)
        _int(self, "first_iterations", 1, 10_000)
        _int(self, "iterations", 1, 10_000)
        _int(self, "run_seed", 0, 2**32 - 1)
        r = self.rate_hz
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            raise ConfigError(f"SessionConfig.rate_hz = {r!r}: must be a positive number", field="SessionConfig.rate_hz")
        steps = 1.0 / (r * TRAJECTORY_DT_S)
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            ok = ", ".join(f"{1 / (n * TRAJECTORY_DT_S):.3g}" for n in (1, 2, 3, 4, 5, 8, 10, 20))
            raise ConfigError(f"SessionConfig.rate_hz = {r!r}: a tick must be a whole number of {TRAJECTORY_DT_S} s "
                              f"waypoints; allowed e.g. {ok} Hz", field="SessionConfig.rate_hz")
        for name in ("blend_s", "min_plan_s", "speed_fraction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"SessionConfig.{name} = {v!r}: must be a positive number", field=f"SessionConfig.{name}")
        g = self.goal_clearance_m
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not 0.0 <= g <= 0.1:
            raise ConfigError(f"SessionConfig.goal_clearance_m = {g!r}: must be in [0, 0.1] m",
                              field="SessionConfig.goal_clearance_m")
        gm = self.goal_clearance_max_m
        if isinstance(gm, bool) or not isinstance(gm, (int, float)) or not g <= gm <= 0.1:
            raise ConfigError(f"SessionConfig.goal_clearance_max_m = {gm!r}: must be in [goal_clearance_m = {g}, "
                              f"0.1] m", field="SessionConfig.goal_clearance_max_m")
        if not 0.0 <= self.limit_margin < 1.0:
            raise ConfigError(f"SessionConfig.limit_margin = {self.limit_margin!r}: must be in [0, 1)",
                              field="SessionConfig.limit_margin")
        if self.duration_s is not None and not (isinstance(self.duration_s, (int, float)) and 0 < self.duration_s <= 600):
            raise ConfigError(f"SessionConfig.duration_s = {self.duration_s!r}: must be in (0, 600] s or None",
                              field="SessionConfig.duration_s")
        if self.render.num_cameras != 1:
            raise ConfigError(f"SessionConfig.render.num_cameras = {self.render.num_cameras}: a session sees through "
                              "one fixed camera", field="SessionConfig.render")

    @property
    def steps_per_tick(self) -> int:
        """Waypoints (TRAJECTORY_DT_S apart) the robot moves per tick."""
        return int(round(1.0 / (self.rate_hz * TRAJECTORY_DT_S)))

    @property
    def period_s(self) -> float:
        return self.steps_per_tick * TRAJECTORY_DT_S


def _int(config, name: str, low: int, high: int) -> None:
    v = getattr(config, name)
    if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
        raise ConfigError(f"SessionConfig.{name} = {v!r}: must be an integer in {low}..{high:,}", field=f"SessionConfig.{name}")
