"""What a session returns: one `Tick` per replanning tick and the `SessionResult` judged on the truth.

`SessionRow` is the typed `/metrics` row (stage "session") that `fmlog tables` reads back: one per
session, flat scalars, key style as `fmlog.plan.rows` (no stage prefix, durations `<what>_s`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

EVENTS = ("replan", "keep", "stop", "hold")


@dataclass
class Tick:
    """One tick. t_s: session time it perceived at [s]; event: what the robot did from plan_start_s on
    ("replan": new plan; "keep": kept its command (the replan failed or came late, the command still
    free in this tick's perception); "stop": braking (stop trajectory); "hold": at rest, stayed).

    q_rad (6,): configuration at t_s. seeds_rad (S, T, 6): the batch (remainder first); plan_rad (T, 6):
    the optimizer's chosen plan (None when nothing was planned); command_rad (N, 6): what the robot
    executes from plan_start_s. latency_s: perception (segment + reconstruct) + seeding + optimization +
    decision, wall clock; render_s apart (the simulated camera)."""

    index: int
    t_s: float
    plan_start_s: float
    event: str
    q_rad: np.ndarray
    seeds_rad: np.ndarray | None
    plan_rad: np.ndarray | None
    command_rad: np.ndarray
    replan_ok: bool
    plan_feasible: bool
    late: bool
    perception_ok: bool
    num_seeds_new: int
    render_s: float
    perception_s: float
    seed_s: float
    optimize_s: float
    decide_s: float
    reason: str = ""

    @property
    def latency_s(self) -> float:
        return self.perception_s + self.seed_s + self.optimize_s + self.decide_s

    def summary(self) -> dict[str, float | int | bool | str]:
        return {"tick": self.index, "t_s": self.t_s, "plan_start_s": self.plan_start_s, "event": self.event,
                "replan_ok": self.replan_ok, "plan_feasible": self.plan_feasible, "late": self.late,
                "perception_ok": self.perception_ok, "num_seeds": 0 if self.seeds_rad is None else len(self.seeds_rad),
                "num_seeds_new": self.num_seeds_new, "render_s": self.render_s, "perception_s": self.perception_s,
                "seed_s": self.seed_s, "optimize_s": self.optimize_s, "decide_s": self.decide_s,
                "latency_s": self.latency_s, "reason": self.reason}


@dataclass(frozen=True)
class SessionRow:
    """The `/metrics` row of one session (stage "session")."""

    STAGE = "session"

    problem_id: str
    scenario: str
    seed: int
    env: int
    init: str
    clock: str
    rate_hz: float
    num_seeds: int
    success: bool  # reached the goal without any contact
    reached_goal: bool
    collision: bool
    first_contact_s: float  # -1: none
    first_contact_link: str
    first_contact_obstacle: str
    min_clearance_m: float
    min_clearance_moving_m: float  # inf: no moving obstacle
    time_to_goal_s: float  # nan: not reached
    duration_s: float
    ticks: int
    replans: int
    failed_replans: int
    deadline_misses: int
    stops: int
    ticks_over_period: int
    perception_mean_s: float
    seed_mean_s: float
    optimize_mean_s: float
    latency_mean_s: float
    latency_p95_s: float
    latency_max_s: float
    wall_time_s: float

    def summary(self) -> dict[str, float | int | bool | str]:
        return asdict(self)


@dataclass
class SessionResult:
    """A whole session: the ticks, the executed motion and the ground truth (`SessionRow`)."""

    row: SessionRow
    ticks: list[Tick]
    times_s: np.ndarray  # (M,) [s]
    executed_rad: np.ndarray  # (M, 6) [rad], TRAJECTORY_DT_S apart from t = 0
    motions: object  # the resolved fmlog.scene.motions.Motions (drop-ins placed)
    verdicts: list = field(default_factory=list)  # fmlog.check.swept.SweptVerdict per tick

    def summary(self) -> dict:
        return self.row.summary()


def latency_stats(values: list[float]) -> tuple[float, float, float]:
    """(mean, 95th percentile, max) of a list of seconds (nan when empty)."""
    if not values:
        return (math.nan,) * 3
    a = np.asarray(values, dtype=np.float64)
    return float(a.mean()), float(np.percentile(a, 95)), float(a.max())
