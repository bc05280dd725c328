"""RRT-Connect through OMPL's Python bindings, with a caller-supplied validity checker.

Bit-reproducible per call: OMPL's seed generator is re-seeded before every try, and every OMPL
object that draws random numbers (planner, sampler, nearest-neighbour structure) is created afresh
after it, so it takes its seed from that sequence; the planner is bounded by work (planner
iterations, i.e. samples, and a number of restarts), never by wall-clock time, so a loaded
machine gives the same path. OMPL's own simplifier (time-bounded) is replaced by
`fmlog.expert.shortcut`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fmlog.errors import ConfigError
from fmlog.expert.shortcut import shortcut_path


@dataclass(frozen=True)
class ExpertConfig:
    """Sampling-based expert, bounded by work: `restarts` tries of at most `max_iterations` planner
    iterations (one sample each), each try with its own seed (RRT-Connect's run time is
    heavy-tailed: a fresh tree solves sooner than a long one); resolution is OMPL's fraction of the
    space extent."""

    planner: str = "RRTConnect"
    max_iterations: int = 400
    restarts: int = 4
    shortcut_rounds: int = 15  # partial shortcuts tried on the solution (see fmlog.expert.shortcut)
    validity_resolution: float = 0.002  # fraction of the state-space extent (when no edge validator)
    range_rad: float = 1.0  # longest tree edge [rad]; 0 = OMPL's default (20 % of the extent)
    # Planning bounds: the box spanned by start and goal, widened by this much per joint [rad] and
    # clipped to the joint limits (the full +-2 pi box is mostly wasted exploration).
    bounds_margin_rad: float = 1.5

    def __post_init__(self):
        if self.planner not in ("RRTConnect", "RRT", "RRTstar"):
            raise ConfigError(f"ExpertConfig.planner={self.planner!r}; allowed: RRTConnect, RRT, RRTstar")
        for name, least in (("max_iterations", 1), ("restarts", 1), ("shortcut_rounds", 0)):
            v = getattr(self, name)
            if not isinstance(v, int) or v < least:
                raise ConfigError(f"ExpertConfig.{name}={v!r}; must be an integer >= {least}")


@dataclass(frozen=True)
class ExpertResult:
    """The planner's path (P, D) [rad] (empty when it failed) and its timings."""

    solved: bool
    path_rad: np.ndarray
    plan_time_s: float
    shortcut_time_s: float
    validity_checks: int
    iterations: int = 0  # planner iterations over all tries
    tries: int = 0

    def summary(self) -> dict:
        return {
            "solved": self.solved,
            "path_states": int(len(self.path_rad)),
            "plan_time_s": self.plan_time_s,
            "shortcut_time_s": self.shortcut_time_s,
            "validity_checks": self.validity_checks,
            "iterations": self.iterations,
            "tries": self.tries,
        }


def _motion_validator(ob, si, d: int, motion_valid, calls):
    class _EdgeValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):  # noqa: N802 - OMPL's name
            calls[0] += 1
            q0 = np.array([s1[i] for i in range(d)])
            q1 = np.array([s2[i] for i in range(d)])
            return bool(motion_valid(q0, q1))

    return _EdgeValidator(si)


def _counter(ob, limit: int, count: list):
    """A termination condition that stops after `limit` evaluations (OMPL evaluates it once per iteration)."""

    def stop() -> bool:
        count[0] += 1
        return count[0] > limit

    return ob.PlannerTerminationCondition(stop)


def _solve_once(start_rad, goal_rad, lo, hi, is_valid, config: ExpertConfig, seed: int, motion_valid, calls):
    """One RRT-Connect try with OMPL seeded by `seed`: (P, D) path or None, and the iterations used."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)  # re-seeding after the first plan makes OMPL warn; it is intended here
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # before any OMPL object that draws numbers exists
    d = len(start_rad)
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for i in range(d):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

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
    iterations = [0]
    ss.solve(_counter(ob, config.max_iterations, iterations))
    used = min(iterations[0], config.max_iterations)
    if not ss.haveExactSolutionPath():
        return None, used
    p = ss.getSolutionPath()
    return np.array([[p.getState(k)[i] for i in range(d)] for k in range(p.getStateCount())]), used


def _edge_checker(is_valid, step_rad: float):
    def motion_valid(a: np.ndarray, b: np.ndarray) -> bool:
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step_rad)))
        return all(is_valid(a + t * (b - a)) for t in np.linspace(0.0, 1.0, n + 1)[1:])

    return motion_valid


def plan_expert(
    start_rad: np.ndarray,
    goal_rad: np.ndarray,
    joint_limits_rad: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    config: ExpertConfig = ExpertConfig(),
    seed: int = 0,
    motion_valid: Callable[[np.ndarray, np.ndarray], bool] | None = None,
) -> ExpertResult:
    """Plan a collision-free joint path from start to goal, then shortcut it.

    start_rad, goal_rad: (D,) [rad]; joint_limits_rad: (D, 2); is_valid(q (D,)) -> bool.
    motion_valid(q0, q1) -> bool, when given, checks a whole edge in one call (batched), replacing
    OMPL's state-by-state discrete motion validator.
    Bit-reproducible: try k re-seeds OMPL with a seed derived from (`seed`, k) and the shortcuts draw
    from a numpy generator seeded by `seed`, so the same inputs give the same path in any process,
    whatever was planned before; no step depends on the clock.
    """
    start_rad, goal_rad = np.asarray(start_rad, dtype=float), np.asarray(goal_rad, dtype=float)
    lo = np.maximum(joint_limits_rad[:, 0], np.minimum(start_rad, goal_rad) - config.bounds_margin_rad)
    hi = np.minimum(joint_limits_rad[:, 1], np.maximum(start_rad, goal_rad) + config.bounds_margin_rad)
    calls, iterations, path = [0], 0, None
    streams = np.random.SeedSequence(int(seed)).spawn(config.restarts + 1)
    t0 = time.perf_counter()
    for k in range(config.restarts):
        try_seed = int(streams[k].generate_state(1, dtype=np.uint32)[0])
        path, used = _solve_once(start_rad, goal_rad, lo, hi, is_valid, config, try_seed, motion_valid, calls)
        iterations += used
        if path is not None:
            break
    plan_s = time.perf_counter() - t0
    if path is None:
        return ExpertResult(False, np.zeros((0, len(start_rad))), plan_s, 0.0, calls[0], iterations, config.restarts)
    t1 = time.perf_counter()
    edge = motion_valid or _edge_checker(is_valid, config.validity_resolution * float(np.linalg.norm(hi - lo)))
    path = shortcut_path(path, edge, np.random.default_rng(streams[-1]), config.shortcut_rounds)
    return ExpertResult(True, path, plan_s, time.perf_counter() - t1, calls[0], iterations, k + 1)
