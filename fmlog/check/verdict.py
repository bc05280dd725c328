"""The checker's results: `Verdict` for a trajectory, `ConfigurationVerdict` for one configuration."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Verdict:
    """Ground-truth judgement of one trajectory (T, 6).

    feasible = starts_at_start and goal_reached and collision_free and within_limits.
    within_limits = position_ok and velocity_ok and acceleration_ok and jerk_ok.
    When infeasible, `first_bad_index` is the earliest offending waypoint (a float when the
    offending configuration lies between waypoints i and i+1), `link` the robot link involved,
    `obstacle` the obstacle name ("self:<link>" for self-collision), `reason` a short phrase.
    """

    feasible: bool
    starts_at_start: bool
    goal_reached: bool
    collision_free: bool
    within_limits: bool
    position_ok: bool
    velocity_ok: bool
    acceleration_ok: bool
    jerk_ok: bool
    max_start_error_rad: float
    max_goal_error_rad: float
    max_velocity_rad_s: float
    max_acceleration_rad_s2: float
    max_jerk_rad_s3: float
    first_bad_index: float | None
    link: str | None
    obstacle: str | None
    reason: str
    num_waypoints: int
    num_checked_configs: int
    num_fcl_calls: int
    time_s: float

    def summary(self) -> dict[str, float | int | bool | str]:
        """Flat scalars (None fields become -1.0 or "")."""
        out = {}
        for k, v in asdict(self).items():
            if v is None:
                v = -1.0 if k == "first_bad_index" else ""
            out[k] = v
        return out

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)


@dataclass(frozen=True)
class ConfigurationVerdict:
    """One configuration: within position limits and collision free (obstacles and self)."""

    free: bool
    within_limits: bool
    collision_free: bool
    link: str | None
    obstacle: str | None
    reason: str

    def summary(self) -> dict[str, float | int | bool | str]:
        return {k: ("" if v is None else v) for k, v in asdict(self).items()}
