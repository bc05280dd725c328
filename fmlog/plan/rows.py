"""The typed `/metrics` rows that analysis depends on: one dataclass per row kind, one key style.

The pipeline builds these and records `row.summary()` under `row.STAGE`; `fmlog.analyze` derives
its Polars schema from the same dataclasses (`fmlog.analyze.load.polars_schema`), so a column is named and typed in
one place. Key style (every stage): no stage prefix (the `stage` column says it), `init` for the
initializer name, durations `<what>_s`. Recordings written before this style are renamed on read
(`fmlog.record.read.LEGACY_KEYS`). Light on purpose: no torch, no polars at import.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class Row:
    """Base of the typed rows: `summary()` is the flat scalars recorded to /metrics."""

    STAGE: ClassVar[str] = ""

    def summary(self) -> dict[str, float | int | bool | str]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CheckRow(Row):
    """Ground truth of one plan's seeds after `budget` optimizer iterations (0 = the seeds themselves)."""

    STAGE: ClassVar[str] = "check"
    init: str
    budget: int
    success: bool
    num_feasible: int
    seed_s: float
    optimize_s: float
    planning_s: float  # seed_s + optimize_s


@dataclass(frozen=True)
class EvalRow(CheckRow):
    """One problem x initializer x budget of `fmlog eval` (what the paper's tables count): the check
    row of that plan, with the problem it belongs to and the perception time it shared."""

    STAGE: ClassVar[str] = "eval"
    env: int
    seed: int
    split: str  # "seen" | "unseen"
    problem_id: str
    num_seeds: int
    perception_s: float  # render + segment + reconstruct of the problem (shared by its initializers)


@dataclass(frozen=True)
class PlanRow(Row):
    """One whole plan: the final verdict and the time of every stage."""

    STAGE: ClassVar[str] = "plan"
    init: str
    success: bool
    best_seed: int
    num_seeds: int
    num_feasible: int
    render_s: float
    segment_s: float
    reconstruct_s: float
    seed_s: float
    optimize_s: float
    check_s: float


@dataclass(frozen=True)
class PoseGoalRow(Row):
    """One pose-goal problem x initializer x budget of `fmlog eval`: which IK goal the plan reached
    and whether that is the configuration the scene sampler picked (the problem's goal_rad)."""

    STAGE: ClassVar[str] = "pose_goal"
    problem_id: str
    init: str
    budget: int
    success: bool
    goals: int  # goal configurations planned to (<= PlanConfig.num_goals)
    ik_solutions: int  # distinct collision-free IK solutions of the pose
    reached_goal: int  # index into the plan's goals, -1 when unsolved
    compared: bool  # solved and the problem has the sampler's goal_rad
    differs_from_sampler: bool  # compared and the reached goal is not the sampler's (> 0.01 rad on a joint)
    other_branch_than_sampler: bool  # compared and not even the sampler's IK branch (joints modulo whole turns)
