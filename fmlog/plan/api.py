"""The one-call Python API: `fmlog.plan(...) -> Plan`, `Plan.save(dir)`, `fmlog.replay(dir)`, `fmlog.load_problem`.

Where it sits: on top of the pipeline (`fmlog.plan.plan_run.run_plan`), which wires the stages
(render -> segment -> reconstruct -> seed -> optimize -> check) and records every result. A plan is
recorded into a temporary run folder that `Plan.save` copies out (record=False skips it)::

    import fmlog
    problem = fmlog.load_problem("fmlog/scene/builtin/demo_problem.json")   # checked for collisions
    plan = fmlog.plan(problem, init="fm-2")                                 # shipped checkpoints, CPU
    print(plan.success, plan.verdict, plan.trajectory_rad.shape, plan.dt_s)
    plan.save("recordings/api-demo")                                        # run.mcap, run.rrd, ...

With one's own sensor data and no problem file, `fmlog.plan(start_rad, goal_rad,
perception=fmlog.Perception.from_points(xyz_m, labels))`: there are no true obstacles then, so no
ground-truth check; `Plan.ground_truth` is False and `success` is the checker's verdict on limits,
self-collision, start and goal together with the optimizer's clearance on the perceived field.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fmlog.errors import PlanningError, ProblemError
from fmlog.plan.plan import PlanConfig
from fmlog.plan.replay import ReplayResult
from fmlog.scene.types import Problem
from fmlog.plan.sensor import Perception

NO_GROUND_TRUTH = ("no ground truth (no true obstacles): limits, self-collision, start and goal checked; "
                   "obstacles only through the perceived field")


@dataclass(frozen=True)
class SeedOutcome:
    """One seed after optimization: its index, feasibility, optimizer cost, verdict and goal."""

    seed: int
    feasible: bool  # ground truth; without it, the checker (no obstacles) and the optimizer's clearance on the perceived field
    cost: float  # the optimizer's final cost
    verdict: str  # the checker's reason ("feasible", "collision ...", ...)
    goal: int  # index into Plan.goals_rad


@dataclass(frozen=True)
class Plan:
    """What `fmlog.plan` returns. Arrays are numpy, joint angles [rad], times [s]; S seeds, T waypoints."""

    problem_id: str
    init: str
    success: bool  # some seed is feasible (see `ground_truth`)
    ground_truth: bool  # True: judged by the checker against the problem's true obstacles
    verdict: str  # the best seed's verdict (or NO_GROUND_TRUTH's note in front of it)
    best_seed: int
    trajectory_rad: np.ndarray  # (T, 6) the best seed's trajectory
    dt_s: float  # time between waypoints
    seeds_rad: np.ndarray  # (S, T, 6) the initializer's seeds
    trajectories_rad: np.ndarray  # (S, T, 6) the optimized seeds
    seed_outcomes: tuple[SeedOutcome, ...]
    times_s: dict[str, float]  # render, segment, reconstruct, seed, optimize, check
    goals_rad: np.ndarray  # (G, 6) the goal configurations planned to (G > 1: a pose goal's IK solutions)
    reached_goal: int  # index into goals_rad of the best feasible seed's goal, -1 if none
    problem: Problem
    config: PlanConfig
    _recording: tempfile.TemporaryDirectory | None = field(default=None, repr=False, compare=False)

    @property
    def duration_s(self) -> float:
        """How long the motion takes: (T - 1) * dt_s."""
        return (len(self.trajectory_rad) - 1) * self.dt_s

    @property
    def planning_s(self) -> float:
        """Seeding + optimization wall time (what the paper's planning-time table counts)."""
        return self.times_s["seed"] + self.times_s["optimize"]

    def summary(self) -> dict[str, float | int | bool | str]:
        return {"problem_id": self.problem_id, "init": self.init, "success": self.success,
                "ground_truth": self.ground_truth, "verdict": self.verdict, "best_seed": self.best_seed,
                "num_seeds": len(self.seed_outcomes), "num_feasible": sum(o.feasible for o in self.seed_outcomes),
                "dt_s": self.dt_s, "duration_s": self.duration_s, "planning_s": self.planning_s,
                **{f"{k}_s": v for k, v in self.times_s.items()}}

    def save(self, out) -> Path:
        """Write the run folder (problem.json, config.json, run.mcap, run.rrd, mesh.ply) to `out`, which
        must be new, empty or an earlier run folder; `fmlog replay` / `fmlog.replay` read it back."""
        from fmlog.plan.run_dir import check_replaceable, staged_run_dir

        if self._recording is None:
            raise PlanningError(f"{self.problem_id}: planned with record=False, so there is nothing to save; "
                                "plan with record=True (the default)")
        out = check_replaceable(out, flag="Plan.save(out)")
        src = Path(self._recording.name) / "run"
        with staged_run_dir(out) as stage:
            for p in src.iterdir():
                shutil.copy2(p, stage / p.name)
        return out


def load_problem(path, *, check_collisions: bool = True) -> Problem:
    """Read and validate a problem file (docs/problem_format.md); start and goal are checked free of
    obstacle and self contact by the ground-truth checker unless check_collisions=False."""
    from fmlog.scene import load_problem as _load

    if not check_collisions:
        return _load(path, in_collision=None)
    from fmlog.check import configs_in_collision

    return _load(path, in_collision=configs_in_collision)


def replay(run_dir) -> ReplayResult:
    """Re-run seeding and optimization of a saved run from its recorded inputs; `.identical` when bit-identical."""
    from fmlog.plan.replay import replay as _replay

    return _replay(run_dir)


def _joint_vector(name: str, value) -> np.ndarray:
    from fmlog.robot import load_ur5e

    q = np.asarray(value, dtype=np.float64) if np.ndim(value) else np.full(1, np.nan)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ProblemError(f"fmlog.plan: {name} = {np.asarray(value).tolist()!r}: expected 6 finite joint angles [rad]")
    lim = load_ur5e().joint_limits
    out = np.flatnonzero((q < lim[:, 0]) | (q > lim[:, 1]))
    if len(out):
        j = int(out[0])
        raise ProblemError(f"fmlog.plan: {name}[{j}] = {q[j]:.4g} rad is outside the joint limits "
                           f"[{lim[j, 0]:.4f}, {lim[j, 1]:.4f}]")
    return q


def _problem(problem, goal_rad, perception) -> tuple[Problem, bool]:
    """-> (the Problem to plan, whether it has true obstacles to check against)."""
    if isinstance(problem, Problem):
        if goal_rad is not None:
            raise ProblemError("fmlog.plan(problem, goal_rad): a Problem has its own goal; give start_rad, goal_rad instead")
        return problem, True
    if isinstance(problem, (str, Path)):
        if goal_rad is not None:
            raise ProblemError(f"fmlog.plan({str(problem)!r}, goal_rad): a problem file has its own goal")
        return load_problem(problem), True
    if goal_rad is None or perception is None:
        raise ProblemError("fmlog.plan: give a Problem or a problem file, or start_rad, goal_rad and perception= "
                           "(fmlog.Perception.from_points / from_depth)")
    start, goal = _joint_vector("start_rad", problem), _joint_vector("goal_rad", goal_rad)
    return Problem(env=0, seed=0, obstacles=(), start_rad=start, goal_rad=goal), False


def plan(problem, goal_rad=None, *, perception: Perception | None = None, init: str = "fm-2", num_seeds: int = 10,
         iterations: int = 25, run_seed: int = 0, device: str = "cpu", checkpoint_dir: str | None = None,
         config: PlanConfig | None = None, record: bool = True, writer: str = "inline") -> Plan:
    """Plan one motion and return a `Plan`.

    problem: a `Problem`, a problem file path, or start_rad (6,) [rad] with goal_rad (6,) [rad] and
    perception (then no true obstacles exist: `Plan.ground_truth` is False). perception: one's own
    sensor data (`fmlog.Perception`); None renders the problem's cameras (its obstacles are then both
    perceived and the ground truth). init: an initializer name (`fmlog.seed.registry`); the next four
    set `PlanConfig` fields (num_seeds S, iterations, run_seed, device), or pass a whole `config`.
    record: keep the run's recordings (in a temporary folder until `Plan.save`); writer: where they
    are encoded, "inline" or "process" (`fmlog.record.Recorder`).
    """
    from fmlog.plan.plan_run import run_plan

    prob, ground_truth = _problem(problem, goal_rad, perception)
    cfg = config if config is not None else PlanConfig(init=init, num_seeds=num_seeds, iterations=iterations,
                                                       run_seed=run_seed, device=device, checkpoint_dir=checkpoint_dir)
    tmp = tempfile.TemporaryDirectory(prefix="fmlog-plan-") if record else None
    out = Path(tmp.name if tmp is not None else tempfile.mkdtemp(prefix="fmlog-plan-")) / "run"
    try:
        kwargs = {} if perception is None else {"perceive_fn": perception.perceive}
        run = run_plan(prob, cfg, out, record=record, writer=writer,
                       metadata={"api": "fmlog.plan", "ground_truth": ground_truth,
                                 "perception": "rendered" if perception is None else perception.source}, **kwargs)
    finally:
        if tmp is None:
            shutil.rmtree(out.parent, ignore_errors=True)
    return _plan_of(run, ground_truth, tmp)


def _plan_of(run, ground_truth: bool, recording) -> Plan:
    """The typed `Plan` of a pipeline `PlanRun`."""
    o = run.outcome
    res = o.optimize_result
    cost = res.cost.detach().cpu().numpy().astype(np.float64)
    opt_ok = res.feasible.detach().cpu().numpy().astype(bool)
    checked = np.asarray(o.feasible, dtype=bool)
    feasible = checked if ground_truth else checked & opt_ok  # no truth: the perceived field's word on obstacles
    best = int(np.flatnonzero(feasible)[np.argmin(cost[feasible])]) if feasible.any() else int(o.best_seed)
    seed_goal = o.seed_goal if o.seed_goal is not None else np.zeros(len(checked), dtype=np.int64)
    outcomes = tuple(SeedOutcome(s, bool(feasible[s]), float(cost[s]), o.verdicts[s].reason, int(seed_goal[s]))
                     for s in range(len(checked)))
    verdict = o.verdicts[best].reason if ground_truth else f"{NO_GROUND_TRUTH}: {o.verdicts[best].reason}"
    if not ground_truth and checked[best] and not opt_ok[best]:
        verdict = f"{NO_GROUND_TRUTH}: too close to the perceived obstacles"
    goals = np.asarray(o.goals_rad if o.goals_rad is not None else run.problem.goal_rad, dtype=np.float64).reshape(-1, 6)
    return Plan(run.problem.problem_id if ground_truth else "own-perception", run.config.init, bool(feasible.any()),
                ground_truth, verdict, best, np.asarray(o.trajectories_rad[best], dtype=np.float64),
                float(run.config.optimize.dt_s), np.asarray(o.seeds_rad), np.asarray(o.trajectories_rad), outcomes,
                {k: float(v) for k, v in o.times_s.items()}, goals,
                int(seed_goal[best]) if feasible.any() else -1, run.problem, run.config, recording)


__all__ = ["Plan", "SeedOutcome", "Perception", "plan", "replay", "load_problem", "NO_GROUND_TRUTH"]
