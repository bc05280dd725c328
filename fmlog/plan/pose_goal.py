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
from fmlog.record.protocol import RecorderProtocol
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
        return {**self.ik.summary(), "goals": len(self.goals_rad), "seed_counts": ",".join(map(str, self.seed_counts))}


SAME_GOAL_RAD = 1e-2  # two goal configurations within this on every joint are the same one


def reached_sampler_pick(problem: Problem, goals: GoalSet, reached: int, modulo_turns: bool = False) -> bool | None:
    """Whether goal `reached` (index into goals.goals_rad) is the problem's goal_rad, the scene sampler's
    pick (modulo_turns: the same IK branch, joints equal up to whole turns); None when there is nothing
    to compare (unsolved, reached = -1, or no goal_rad)."""
    if reached < 0 or problem.goal_rad is None:
        return None
    gap = np.abs(goals.goals_rad[reached] - np.asarray(problem.goal_rad))
    if modulo_turns:
        gap = np.abs(np.remainder(gap + np.pi, 2 * np.pi) - np.pi)
    return bool(gap.max() <= SAME_GOAL_RAD)


def split_seeds(num_seeds: int, num_goals: int) -> tuple[int, ...]:
    """S seeds over G goals as evenly as possible, earlier goals first; goals that get none are dropped."""
    g = max(1, min(num_goals, num_seeds))
    return tuple(num_seeds // g + (1 if i < num_seeds % g else 0) for i in range(g))


def _branches_first(sol: np.ndarray, start_rad: np.ndarray, tol_rad: float) -> np.ndarray:
    """Order of the solutions (M, 6): one per IK branch first (its copy nearest the start, branches by that
    distance), then the rest by distance. Copies of one branch differ by whole turns of some joints and
    put the arm in the same place; other branches (elbow, shoulder, wrist flips) are different arm shapes."""
    dist = np.linalg.norm(sol - start_rad, axis=-1)
    wrapped = np.remainder(sol + np.pi, 2 * np.pi) - np.pi  # (M, 6) in [-pi, pi)
    gap = np.abs(wrapped[:, None] - wrapped[None])
    same = np.minimum(gap, 2 * np.pi - gap).max(axis=-1) <= tol_rad  # (M, M) same branch
    firsts, rest, seen = [], [], np.zeros(len(sol), dtype=bool)
    for i in np.argsort(dist, kind="stable"):
        (rest if seen[i] else firsts).append(int(i))
        seen |= same[i]
    return np.array(firsts + rest, dtype=np.int64)


def _describe(pose) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in pose.as_list()) + ")"


def resolve_goal_pose(problem: Problem, num_goals: int, num_seeds: int, config: IkConfig,
                      generator: torch.Generator, where: str = "goal_pose") -> GoalSet:
    """Solve `problem.goal_pose` into up to `num_goals` goal configurations, the seeds split among them.

    Keeps distinct collision-free IK solutions: one per IK branch first (branches ordered by the
    joint-space distance of their copy nearest the start), then further copies by distance;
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
    order = _branches_first(sol, np.asarray(problem.start_rad), config.distinct_rad)
    counts = split_seeds(num_seeds, min(num_goals, len(sol)))
    return GoalSet(sol[order[: len(counts)]], counts, ik)


def plan_goals(problem: Problem, config, rec: RecorderProtocol, seeds) -> GoalSet | None:
    """The pipeline's IK stage: None for a joint-goal problem; else the resolved GoalSet, recorded
    (`/ik/result`, `/ik/solutions`, an "ik" metrics row). config: PlanConfig (num_goals, num_seeds, ik)."""
    if problem.goal_pose is None:
        return None
    with rec.stage("ik"):
        goals = resolve_goal_pose(problem, config.num_goals, config.num_seeds, config.ik, seeds.torch("ik"))
        sol = goals.ik.solutions(0)
        index = np.array([int(np.flatnonzero((sol == g).all(axis=1))[0]) for g in goals.goals_rad])
        keep = goals.ik.pose_index == 0
        rec.ik_solutions(problem.goal_pose.T_base_tool(), sol, index, goals.ik.position_error_m[keep],
                         goals.ik.rotation_error_rad[keep], {"goal_pose": problem.goal_pose.as_list(),
                                                             "seed_counts": list(goals.seed_counts)})
        rec.metrics("ik", goals.summary())
    return goals
