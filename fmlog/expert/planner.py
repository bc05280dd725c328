"""RRT-Connect through OMPL's Python bindings, with a caller-supplied validity checker."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fmlog.errors import ConfigError


@dataclass(frozen=True)
class ExpertConfig:
    """Sampling-based expert. Times in seconds; resolution is OMPL's fraction of the space extent."""

    planner: str = "RRTConnect"
    time_limit_s: float = 2.0
    simplify_time_s: float = 0.3
    validity_resolution: float = 0.002  # fraction of the state-space extent (when no edge validator)
    range_rad: float = 1.0  # longest tree edge [rad]; 0 = OMPL's default (20 % of the extent)
    # Planning bounds: the box spanned by start and goal, widened by this much per joint [rad] and
    # clipped to the joint limits (the full +-2 pi box is mostly wasted exploration).
    bounds_margin_rad: float = 1.5

    def __post_init__(self):
        if self.planner not in ("RRTConnect", "RRT", "RRTstar"):
            raise ConfigError(f"ExpertConfig.planner={self.planner!r}; allowed: RRTConnect, RRT, RRTstar")
        if self.time_limit_s <= 0:
            raise ConfigError(f"ExpertConfig.time_limit_s={self.time_limit_s}; must be > 0")


@dataclass(frozen=True)
class ExpertResult:
    """The planner's path (P, D) [rad] (empty when it failed) and its timings."""

    solved: bool
    path_rad: np.ndarray
    plan_time_s: float
    simplify_time_s: float
    validity_checks: int

    def summary(self) -> dict:
        return {
            "solved": self.solved,
            "path_states": int(len(self.path_rad)),
            "plan_time_s": self.plan_time_s,
            "simplify_time_s": self.simplify_time_s,
            "validity_checks": self.validity_checks,
        }


_OMPL_SEEDED = False


def _motion_validator(ob, si, d: int, motion_valid, calls):
    class _EdgeValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):  # noqa: N802 - OMPL's name
            calls[0] += 1
            q0 = np.array([s1[i] for i in range(d)])
            q1 = np.array([s2[i] for i in range(d)])
            return bool(motion_valid(q0, q1))

    return _EdgeValidator(si)


def _seed_ompl_once(ou, seed: int) -> None:
    global _OMPL_SEEDED
    if not _OMPL_SEEDED:
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
        _OMPL_SEEDED = True


def plan_expert(
    start_rad: np.ndarray,
    goal_rad: np.ndarray,
    joint_limits_rad: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    config: ExpertConfig = ExpertConfig(),
    seed: int = 0,
    motion_valid: Callable[[np.ndarray, np.ndarray], bool] | None = None,
) -> ExpertResult:
    """Plan a collision-free joint path from start to goal.

    start_rad, goal_rad: (D,) [rad]; joint_limits_rad: (D, 2); is_valid(q (D,)) -> bool.
    motion_valid(q0, q1) -> bool, when given, checks a whole edge in one call (batched), replacing
    OMPL's state-by-state discrete motion validator.
    `seed` seeds OMPL's process-global RNG the first time a process plans (OMPL allows setting it
    only once), so expert paths are reproducible per fresh worker process, not per call.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    _seed_ompl_once(ou, seed)
    d = len(start_rad)
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    lo = np.maximum(joint_limits_rad[:, 0], np.minimum(start_rad, goal_rad) - config.bounds_margin_rad)
    hi = np.minimum(joint_limits_rad[:, 1], np.maximum(start_rad, goal_rad) + config.bounds_margin_rad)
    for i in range(d):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    calls = [0]

    def valid(state) -> bool:
        calls[0] += 1
        return bool(is_valid(np.array([state[i] for i in range(d)])))

    ss.setStateValidityChecker(valid)
    start, goal = space.allocState(), space.allocState()
    for i in range(d):
        start[i], goal[i] = float(start_rad[i]), float(goal_rad[i])
    ss.setStartAndGoalStates(start, goal)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(config.validity_resolution)
    if motion_valid is not None:
        validator = _motion_validator(ob, si, d, motion_valid, calls)
        si.setMotionValidator(validator)
    planner = getattr(og, config.planner)(si)
    if config.range_rad > 0:
        planner.setRange(config.range_rad)
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    status = ss.solve(config.time_limit_s)
    plan_s = time.perf_counter() - t0
    solved = bool(ss.haveExactSolutionPath())
    simplify_s = 0.0
    path = np.zeros((0, d))
    if solved:
        t1 = time.perf_counter()
        ss.simplifySolution(config.simplify_time_s)
        simplify_s = time.perf_counter() - t1
        p = ss.getSolutionPath()
        path = np.array([[p.getState(k)[i] for i in range(d)] for k in range(p.getStateCount())])
    del status
    return ExpertResult(solved, path, plan_s, simplify_s, calls[0])
