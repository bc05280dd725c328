"""`plan_to_dir`: one problem planned into a run folder (problem.json, config.json, run.mcap, run.rrd, mesh.ply).

The library half of `fmlog plan` (and of `fmlog demo`, `fmlog.plan()` and the planning benchmark): it
wires the recorder around `plan.perceive` / `plan.seed_and_optimize` and lays out the folder that
`fmlog replay` reads back. The commands only parse flags and print.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fmlog.configs import to_dict
from fmlog.outputs import write_marker
from fmlog.plan.plan import Perception, PlanConfig, PlanOutcome, perceive, seed_and_optimize
from fmlog.plan.pose_goal import GoalSet, plan_goals, reached_sampler_pick
from fmlog.plan.rng import StageSeeds
from fmlog.plan.run_dir import (CONFIG_FILE, MESH_FILE, PROBLEM_FILE, RECORDING_NAME, RUN_KIND, check_replaceable,
                             staged_run_dir, write_json)
from fmlog.scene.types import Problem


@dataclass(frozen=True)
class PlanRun:
    """What `run_plan` leaves: the outcome, the pose goal's IK goals (None for a joint goal), the folder."""

    problem: Problem
    config: PlanConfig
    outcome: PlanOutcome
    goals: GoalSet | None
    out: Path
    recorded: bool


def run_plan(problem: Problem, config: PlanConfig, out: Path, record: bool = True, writer: str = "process",
             perceive_fn: Callable[..., Perception] = perceive, metadata: dict | None = None) -> PlanRun:
    """Plan `problem` into run folder `out` (see `plan_to_dir`) and return the outcome itself.

    perceive_fn(problem, config, rec, seeds, goals_rad=...) -> Perception: how the planner learns the
    scene; `plan.perceive` (render the problem's cameras, segment, reconstruct) by default, or a
    user's own sensor data (`fmlog.plan.sensor`). metadata: more run metadata (JSON-able).
    A recorded run ends with the robot's motion along the best seed (`Recorder.motion`).
    """
    from fmlog.reconstruct import export_mesh
    from fmlog.record import NullRecorder, Recorder
    from fmlog.scene import save_problem

    out = check_replaceable(out)  # never replaces a folder that is not a run folder
    seeds = StageSeeds.derive(config.run_seed)
    run_id = f"{RECORDING_NAME}-{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:6]}"
    meta = {"command": "plan", "config": to_dict(config), "seeds": seeds.as_dict(), "problem_id": problem.problem_id,
            "run_id": run_id, **(metadata or {})}
    with staged_run_dir(out) as stage:  # the old run (if any) stays until this one has finished
        write_marker(stage, RUN_KIND, run_id)  # first: the folder is fmlog's from its first file on
        save_problem(problem, stage / PROBLEM_FILE)
        write_json(stage / CONFIG_FILE, to_dict(config))
        rec = (Recorder(stage, name=RECORDING_NAME, metadata=meta, writer=writer, expect_motion=True) if record
               else NullRecorder())
        with rec:
            with rec.set_problem(problem.problem_id):
                rec.scene(problem)
                goals = plan_goals(problem, config, rec, seeds)  # IK first: a bad pose fails before perception
                perception = perceive_fn(problem, config, rec, seeds,
                                         goals_rad=None if goals is None else goals.goals_rad)
                if record and perception.mesh is not None and len(perception.mesh.faces):
                    export_mesh(perception.mesh, stage / MESH_FILE)
                outcome = seed_and_optimize(problem, perception, config, rec, seeds, goals=goals)
                rec.motion(outcome.trajectories_rad[outcome.best_seed], float(config.optimize.dt_s), seeds_rad=outcome.seeds_rad,
                           trajectories_rad=outcome.trajectories_rad, feasible=outcome.feasible,
                           best_seed=outcome.best_seed)
    return PlanRun(problem, config, outcome, goals, out, record)


def plan_to_dir(problem: Problem, config: PlanConfig, out: Path, record: bool = True, writer: str = "process") -> dict:
    """Plan `problem` into run folder `out`; returns the JSON-able result (verdict, times, recordings).

    The run is written in `.<out>.partial-<pid>-<id>/` beside `out`, marked as fmlog's
    (`fmlog-run.json`, holding the run id), and replaces `out` only when it has finished
    (`run_dir.staged_run_dir`, under the lock of `out`): a failed or killed re-plan leaves the
    previous run as it was, and a second plan into `out` meanwhile is refused.
    record=False runs with a NullRecorder (for overhead measurements); problem.json and config.json
    are written either way. writer: `Recorder(writer=)`, "process" (default: the files are encoded and
    written by a writer process, beside the planner) or "inline".
    A recorded run also holds mesh.ply, the reconstructed obstacle surface (not written with record=False).
    """
    return run_report(run_plan(problem, config, out, record=record, writer=writer))


def run_report(run: PlanRun) -> dict:
    """The JSON-able result `fmlog plan` prints for a `PlanRun`."""
    problem, config, outcome, goals, out = run.problem, run.config, run.outcome, run.goals, run.out
    best = outcome.verdicts[outcome.best_seed]
    return {"problem_id": problem.problem_id, "init": config.init, "success": outcome.success,
            **(_goal_report(problem, goals, outcome) if goals is not None else {}),
            "best_seed": outcome.best_seed, "num_feasible": int(outcome.feasible.sum()),
            "num_seeds": int(len(outcome.feasible)), "best_verdict": best.reason,
            "times_s": {k: round(v, 6) for k, v in outcome.times_s.items()},
            "recordings": [str(out / f"{RECORDING_NAME}{s}") for s in (".mcap", ".rrd")] if run.recorded else [],
            "mesh": str(out / MESH_FILE) if (out / MESH_FILE).exists() else None}


def _goal_report(problem: Problem, goals, outcome) -> dict:
    """Which IK goal the plan reached (index into goals_rad, -1 for none) and whether it is the
    configuration in the problem's goal_rad (the sampler's pick), when the problem has one."""
    reached = outcome.reached_goal()
    out = {"goal_pose": problem.goal_pose.as_list(), "ik_solutions": int(len(goals.ik.q_rad)),
           "goals_rad": [[round(float(v), 6) for v in g] for g in goals.goals_rad],
           "seed_counts": list(goals.seed_counts), "reached_goal": reached}
    same = reached_sampler_pick(problem, goals, reached)
    if same is not None:
        out["reached_is_problem_goal_rad"] = same
    return out
