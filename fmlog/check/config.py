"""Configuration of the ground-truth checker (`fmlog.check`).

The project's trajectories are T = 128 waypoints spaced `TRAJECTORY_DT_S` = 0.05 s apart, so a
trajectory lasts 127 x 0.05 = 6.35 s. With that step, a smooth (minimum-jerk) move of 3 rad on one
joint peaks at 0.89 rad/s, 0.43 rad/s^2 and 0.73 rad/s^3 (limits pi, 12, 500), and even a 6 rad
move stays at 1.8 rad/s; finite-difference jerk tolerates waypoint jitter of a few mrad.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError
from fmlog.scene.types import NUM_WAYPOINTS, TRAJECTORY_DT_S

DEFAULT_DT_S = TRAJECTORY_DT_S  # the project's trajectory time step [s]
MIN_DT_S, MAX_DT_S = 1e-4, 3600.0  # a 10 kHz controller .. one waypoint an hour (at 1e-300 s the jerk overflows)
__all__ = ["CheckConfig", "DEFAULT_DT_S", "NUM_WAYPOINTS"]


@dataclass(frozen=True)
class CheckConfig:
    """How a trajectory is judged.

    dt_s: time between waypoints [s] (default 0.05, see module doc).
    goal_tol_rad: the last waypoint must be within this of the goal, per joint (default 0.01).
    goal_position_tol_m, goal_rotation_tol_rad: for a problem with a goal_pose, tool0 at the last
        waypoint must be this close to the pose (defaults 1 mm, 0.01 rad); any IK solution counts.
    start_tol_rad: the first waypoint must be within this of the start, per joint (default 0.01).
    max_step_rad: collision is checked along the whole motion, at configurations linearly
        interpolated between waypoints no more than this apart on any joint (default 0.01).
    limit_tol: relative slack on the velocity/acceleration/jerk limits (default 1e-6).
    check_self_collision: also check `robot.self_collision_pairs` (default True).
    """

    dt_s: float = DEFAULT_DT_S
    goal_tol_rad: float = 0.01
    goal_position_tol_m: float = 1e-3
    goal_rotation_tol_rad: float = 0.01
    start_tol_rad: float = 0.01
    max_step_rad: float = 0.01
    limit_tol: float = 1e-6
    check_self_collision: bool = True

    def __post_init__(self):
        for name in ("dt_s", "goal_tol_rad", "goal_position_tol_m", "goal_rotation_tol_rad", "start_tol_rad",
                     "max_step_rad"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and v == v and v != float("inf")):
                raise ConfigError(f"CheckConfig.{name} = {v!r}: must be a finite number > 0")
        if not MIN_DT_S <= self.dt_s <= MAX_DT_S:  # beyond, the derivatives overflow (jerk ~ dq / dt^3) or mean nothing
            raise ConfigError(f"CheckConfig.dt_s = {self.dt_s!r}: must be in [{MIN_DT_S:g}, {MAX_DT_S:g}] s "
                              f"(the time between waypoints)")
        if not (0 <= self.limit_tol < 1):
            raise ConfigError(f"CheckConfig.limit_tol = {self.limit_tol!r}: must be in [0, 1)")
