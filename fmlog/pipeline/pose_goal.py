"""Pose goals: a tool0 pose -> up to G distinct collision-free goal configurations, seeds split among them.

Wiring between the problem (its `goal_pose`), the IK solver (`fmlog.robot.ik`) and the ground-truth
checker (`fmlog.check.configs_in_collision`, handed to the solver as its collision filter). The
planner then seeds and optimizes towards every kept goal and reports which one it reached.
A pose that no restart reaches, or whose every solution is in collision, is a `ProblemError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fmlog.check import configs_in_collision
from fmlog.errors import ProblemError
from fmlog.robot.ik import IkConfig, IkResult, solve_ik
from fmlog.scene.types import Problem


@dataclass(frozen=True)
class GoalSet:
    """The goal configurations a pose-goal plan aims at, and which seeds aim at which."""

    goals_rad: np.ndarray  # (G, 6) [rad], nearest to the start first
    seed_counts: tuple[int, ...]  # (G,) seeds per goal, summing to the plan's S
    ik: IkResult  # every distinct collision-free solution (G of them are kept)

    @property
    def seed_goal(self) -> np.ndarray:
        """(S,) int: the goal index of each seed (seeds are grouped by goal, in goal order)."""
        return np.repeat(np.arange(len(self.seed_counts)), self.seed_counts)

    def summary(self) -> dict[str, float | int | bool | str]:
        return {**self.ik.summary(), "goals": len(self.goals_rad), "goal_seed_counts": ",".join(map(str, self.seed_counts))}


def split_seeds(num_seeds: int, num_goals: int) -> tuple[int, ...]:
    """S seeds over G goals as evenly as possible, earlier goals first; goals that get none are dropped."""
    g = max(1, min(num_goals, num_seeds))
    return tuple(num_seeds // g + (1 if i < num_seeds % g else 0) for i in range(g))


def _describe(pose) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in pose.as_list()) + ")"


def resolve_goal_pose(problem: Problem, num_goals: int, num_seeds: int, config: IkConfig,
                      generator: torch.Generator, where: str = "goal_pose") -> GoalSet:
    """Solve `problem.goal_pose` into up to `num_goals` goal configurations, the seeds split among them.

    Keeps the distinct collision-free IK solutions nearest the start (joint-space Euclidean distance);
    raises ProblemError (naming `where`) when none is reachable or all are in collision."""
    pose = problem.goal_pose
    if pose is None:
        raise ProblemError(f"{where}: the problem has no goal_pose")
    ik = solve_ik(pose.T_base_tool(), config, generator,
                  is_valid=lambda q: ~configs_in_collision(problem.obstacles, q))
    if ik.num_converged[0] == 0:
        raise ProblemError(
            f"{where} {_describe(pose)} is unreachable: none of {config.num_restarts} IK restarts came within "
            f"{config.position_tolerance_m:g} m / {config.rotation_tolerance_rad:g} rad (closest "
            f"{ik.best_position_error_m[0]:.3g} m, {ik.best_rotation_error_rad[0]:.3g} rad)")
    if not ik.solved[0]:
        raise ProblemError(
            f"{where} {_describe(pose)}: all {int(ik.num_distinct[0])} distinct IK solutions are in collision "
            "(obstacle or self contact)")
    sol = ik.solutions(0)
    order = np.argsort(np.linalg.norm(sol - np.asarray(problem.start_rad), axis=-1), kind="stable")
    counts = split_seeds(num_seeds, min(num_goals, len(sol)))
    return GoalSet(sol[order[: len(counts)]], counts, ik)
