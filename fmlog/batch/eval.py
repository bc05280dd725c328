"""Evaluation: plan every validation problem with every initializer at every budget, recorded.

Per problem: perceive once (one rendered camera -> cloud -> reconstructed collision field), then for
each initializer seed -> optimize up to the largest budget -> ground-truth check of every seed at
each budget, read off the one run (the optimizer's schedule does not depend on the budget, so
this equals separate runs; tested in tests/optimize). A problem counts as solved at a budget when
at least one of its seeds is feasible. Results are `/metrics` rows of stage "eval" (one per
problem x initializer x budget); `/eval/problem` marks a problem finished, so a crashed run resumes.
A problem counts as failed for `--rrd failures` when any initializer fails it at the largest budget
(every failure row of the tables can then be looked at in the .rrd).
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmlog.errors import ConfigError, ProblemError
from fmlog.batch.expert_problem import problem_seed
from fmlog.optimize import OptimizeConfig
from fmlog.plan.plan import PlanConfig, perceive, seed_and_optimize
from fmlog.plan.rng import StageSeeds
from fmlog.plan.pose_goal import plan_goals, reached_sampler_pick
from fmlog.plan.rows import EvalRow, PoseGoalRow
from fmlog.batch.shards import run_sharded
from fmlog.render import RenderConfig
from fmlog.seed.registry import INITIALIZER_NAMES, initializer_spec
from fmlog.record import topics as tp
from fmlog.record.protocol import RecorderProtocol

SPLIT_OF = {"seen": "val", "unseen": "unseen"}  # evaluation split -> dataset split


@dataclass(frozen=True)
class EvalConfig:
    inits: tuple[str, ...] = INITIALIZER_NAMES
    budgets: tuple[int, ...] = (0, 5, 25, 100)
    splits: tuple[str, ...] = ("seen", "unseen")
    num_seeds: int = 10
    limit_per_env: int = 0  # 0 = every validation problem
    max_per_split: int = 0  # 0 = all; else the first N of each split by subset_rank (a fixed rule)
    checkpoint_dir: str | None = None
    render: RenderConfig = RenderConfig(width=160, height=120, num_cameras=1)
    record_stride: int = 25
    cameras: int = 1  # views fused by the reconstruction (1 = the paper's setting)
    device: str = "cpu"
    compile: bool = False  # the optimizer through torch.compile (`OptimizeConfig.compile`)

    def __post_init__(self):
        bad = [s for s in self.splits if s not in SPLIT_OF]
        if bad or not self.splits:
            raise ConfigError(f"EvalConfig.splits = {self.splits}: unknown {bad}; allowed {sorted(SPLIT_OF)}",
                              field="EvalConfig.splits")
        if not self.budgets or min(self.budgets) < 0:
            raise ConfigError(f"EvalConfig.budgets = {self.budgets}: need non-negative iteration counts",
                              field="EvalConfig.budgets")
        if not self.inits:
            raise ConfigError("EvalConfig.inits is empty: name at least one initializer", field="EvalConfig.inits")
        for name in self.inits:
            try:
                initializer_spec(name)
            except ConfigError as err:
                raise ConfigError(f"EvalConfig.inits: {err}", field="EvalConfig.inits") from None
        if not isinstance(self.num_seeds, int) or self.num_seeds < 1:
            raise ConfigError(f"EvalConfig.num_seeds = {self.num_seeds!r}: must be an integer >= 1",
                              field="EvalConfig.num_seeds")
        for name in ("max_per_split", "limit_per_env"):
            if getattr(self, name) < 0:
                raise ConfigError(f"EvalConfig.{name} = {getattr(self, name)}: need >= 0 (0 = all)",
                                  field=f"EvalConfig.{name}")

    def plan_config(self, init: str) -> PlanConfig:
        return PlanConfig(init=init, num_seeds=self.num_seeds, iterations=max(self.budgets), camera=0,
                          perception_cameras=self.cameras, checkpoint_dir=self.checkpoint_dir, device=self.device,
                          record_stride=self.record_stride,
                          render=self.render, optimize=OptimizeConfig(compile=self.compile))


SUBSET_RULE = "first N of each split by sha256(problem_id), ascending"


def subset_rank(problem_id: str) -> str:
    """The fixed order of the evaluation subset: a problem's sha256 hex digest (independent of
    env, seed and of which problems a dataset happens to hold, so a larger N only adds problems)."""
    return hashlib.sha256(problem_id.encode()).hexdigest()


def select_problems(ds, config: EvalConfig) -> list[dict]:
    """The evaluation items: {problem, env, seed, split, problem_id} of the requested splits.

    limit_per_env: the lowest seeds of each env; max_per_split: the first N by `subset_rank`.
    """
    items = []
    for split in config.splits:
        sub = ds.select(ds.split == SPLIT_OF[split])
        chosen = []
        for env in sorted(set(sub.env.tolist())):
            idx = np.flatnonzero(sub.env == env)
            idx = idx[np.argsort(sub.seed[idx], kind="stable")]
            if config.limit_per_env:
                idx = idx[: config.limit_per_env]
            chosen += idx.tolist()
        if config.max_per_split:
            keep = set(sorted(chosen, key=lambda i: subset_rank(str(sub.problem_id[i])))[: config.max_per_split])
            chosen = [i for i in chosen if i in keep]
        items += [{"problem": sub.problems[i], "env": int(sub.env[i]), "seed": int(sub.seed[i]), "split": split,
                   "problem_id": str(sub.problem_id[i])} for i in chosen]
    return items


def finished(out_dir) -> set[str]:
    """Problem ids with a `/eval/problem` record in the folder's recordings."""
    from fmlog.record.read import iter_bundles, mcap_paths

    if not Path(out_dir).exists():
        return set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {b.attrs["problem_id"] for b in iter_bundles(mcap_paths(out_dir), tp.EVAL_PROBLEM)}


def load_initializers(config: EvalConfig) -> dict:
    """{name: initializer} for every configured initializer (checkpoints loaded once per worker)."""
    from fmlog.seed import make_initializer

    return {name: make_initializer(name, checkpoint_dir=config.checkpoint_dir, device=config.device)
            for name in config.inits}


def evaluate_problem(item: dict, rec: RecorderProtocol, initializers: dict, config: EvalConfig) -> dict:
    """Perceive once, then every initializer at every budget; returns a summary for the progress bar."""
    from fmlog.check import configs_in_collision
    from fmlog.scene import problem_from_dict

    problem = problem_from_dict(item["problem"], where=item["problem_id"], in_collision=configs_in_collision)
    seeds = StageSeeds.derive(problem_seed(problem.env, problem.seed))
    base = {"env": item["env"], "seed": item["seed"], "split": item["split"], "problem_id": item["problem_id"]}
    with rec.set_problem(problem.problem_id):
        rec.scene(problem)
        try:
            goals = plan_goals(problem, config.plan_config(config.inits[0]), rec, seeds)  # None for joint goals
        except ProblemError as err:  # a pose goal whose IK finds no free goal: every initializer fails it
            rec.log(f"{problem.problem_id}: {err}", level="WARNING")
            solved = _record_unsolved(problem, base, config, rec)
        else:
            solved = _plan_every_init(problem, goals, base, rec, initializers, config, seeds)
        rec.arrays(tp.EVAL_PROBLEM, {**base, "solved": solved}, done=np.ones(1, dtype=bool))
        rec.flush()
        rec.end_problem(failed=not all(solved.values()))
    return {**base, **{f"solved_{k}": v for k, v in solved.items()}}


def _plan_every_init(problem, goals, base: dict, rec: RecorderProtocol, initializers: dict, config: EvalConfig,
                     seeds) -> dict:
    """Perceive once, plan with every initializer, record the rows; {init: solved at the largest budget}."""
    perception = perceive(problem, config.plan_config(config.inits[0]), rec, seeds)
    perceive_s = sum(perception.times_s.values())
    solved = {}
    for name in config.inits:
        out = seed_and_optimize(problem, perception, config.plan_config(name), rec, seeds,
                                initializer=initializers[name], budgets=config.budgets, goals=goals)
        for b, bo in sorted(out.by_budget.items()):
            row = EvalRow(**base, init=name, budget=b, success=bo.success, num_feasible=int(bo.feasible.sum()),
                          num_seeds=int(len(bo.feasible)), seed_s=out.times_s["seed"],
                          optimize_s=bo.optimize_time_s, planning_s=out.times_s["seed"] + bo.optimize_time_s,
                          perception_s=perceive_s)
            rec.metrics(row.STAGE, row.summary())
            if goals is not None:
                pose_row = pose_goal_row(problem, goals, out, name, b)
                rec.metrics(pose_row.STAGE, pose_row.summary())
        solved[name] = out.by_budget[max(config.budgets)].success
    return solved


def _record_unsolved(problem, base: dict, config: EvalConfig, rec: RecorderProtocol) -> dict:
    """Failure rows (no plan ran) for every initializer and budget of a problem the planner cannot pose."""
    for name in config.inits:
        for b in sorted(set(config.budgets)):
            rec.metrics(EvalRow.STAGE, EvalRow(**base, init=name, budget=b, success=False, num_feasible=0,
                                               num_seeds=config.num_seeds, seed_s=0.0, optimize_s=0.0,
                                               planning_s=0.0, perception_s=0.0).summary())
            rec.metrics(PoseGoalRow.STAGE, PoseGoalRow(problem.problem_id, name, b, False, 0, 0, -1, False,
                                                       False, False).summary())
    return {name: False for name in config.inits}


def pose_goal_row(problem, goals, outcome, init: str, budget: int) -> PoseGoalRow:
    """The PoseGoalRow of one plan of a pose-goal problem at `budget`."""
    reached = outcome.reached_goal(budget)
    same = reached_sampler_pick(problem, goals, reached)
    branch = reached_sampler_pick(problem, goals, reached, modulo_turns=True)
    return PoseGoalRow(problem.problem_id, init, budget, reached >= 0, len(goals.goals_rad), len(goals.ik.q_rad),
                       reached, same is not None, same is False, branch is False)


def _work(item, rec: RecorderProtocol, state, config: EvalConfig) -> dict:
    return evaluate_problem(item, rec, state, config)


def success_summary(summaries: list[dict], inits, budget: int) -> str:
    """'fm-2 41/50 82% | linear-batch 30/50 60% (at 100 it.)': each initializer's solved share so far."""
    n = len(summaries)
    parts = [f"{name} {k}/{n} {100 * k / n:.0f}%" for name in inits
             for k in [sum(bool(s.get(f"solved_{name}")) for s in summaries)]]
    return " | ".join(parts) + f" (at {budget} it.)"


def evaluate(ds, config: EvalConfig, out_dir, workers: int = 1, progress: bool = True,
             metadata: dict | None = None, backend: str = "local", address: str | None = None,
             rrd: str = "all") -> dict:
    """Evaluate the unfinished problems of `ds` into `out_dir`; returns counts and time.

    rrd: "all" | "failures" (problems some initializer failed at the largest budget) | "none"."""
    import functools

    t0 = time.perf_counter()
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    items = select_problems(ds, config)
    done = finished(out_dir)
    todo = [it for it in items if it["problem_id"] not in done]
    run_sharded(todo, functools.partial(_work, config=config), out_dir, "eval", dict(metadata or {}),
                workers=workers, setup=functools.partial(load_initializers, config), progress=progress, desc="eval",
                backend=backend, address=address, rrd=rrd,
                summarize=functools.partial(success_summary, inits=config.inits, budget=max(config.budgets)))
    return {"problems": len(items), "already_done": len(items) - len(todo), "evaluated": len(todo),
            "time_s": time.perf_counter() - t0, "config": dataclasses.asdict(config)}


def evaluate_folder(data, config: EvalConfig, out_dir, workers: int = 1, progress: bool = True,
                    backend: str = "local", address: str | None = None, rrd: str = "all", notify=None) -> dict:
    """`fmlog eval`: every initializer built (fail fast: unknown name, missing checkpoint), the
    dataset folder `data` read, the run's provenance (dataset hash, checkpoints, subset rule) checked
    against what `out_dir` already holds (a resume must be the same experiment), then `evaluate`.
    notify(line): where a note about the folder goes (a resume with another --rrd), before the run."""
    from fmlog.batch.dataset import content_hash, dataset_info, load_dataset
    from fmlog.batch.resume import check_resume, rrd_resume_note, used_checkpoints
    from fmlog.batch.shards import check_backend

    check_backend(backend, address)
    load_initializers(config)
    info = dataset_info(data)
    ds = load_dataset(data)
    meta = {"command": "eval", "data": str(data), "dataset": info, "dataset_hash": content_hash(ds),
            "checkpoints": used_checkpoints(config.inits, config.checkpoint_dir),
            "subset_rule": SUBSET_RULE if config.max_per_split else "all"}
    from fmlog.outputs import folder_lock

    with folder_lock(out_dir):  # one writer per evaluation folder: a second eval into it is refused, naming this pid
        check_resume(out_dir, meta)
        note = rrd_resume_note(out_dir, "eval", rrd)
        if note and notify is not None:
            notify(note)
        return evaluate(ds, config, out_dir, workers=workers, progress=progress, metadata=meta, backend=backend,
                        address=address, rrd=rrd)
