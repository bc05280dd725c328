"""One planning problem through the whole chain, recorded.

render -> segment -> reconstruct (perception, from one camera of the six, or several fused) -> seed -> optimize ->
check (ground truth, every optimized seed). `perceive` and `seed_and_optimize` are separate so
evaluation can perceive once and try every initializer on the same collision field.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from fmlog.check import CheckConfig, check
from fmlog.errors import ConfigError, PlanningError
from fmlog.optimize import OptimizeConfig, optimize
from fmlog.optimize.result import concat_results
from fmlog.plan.limits import MAX_ITERATIONS, MAX_SEED, MAX_SEEDS
from fmlog.plan.payloads import PlanInputs
from fmlog.plan.rng import StageSeeds
from fmlog.plan.rows import CheckRow, PlanRow
from fmlog.reconstruct import ObservedView, ReconstructConfig, reconstruct
from fmlog.robot import load_ur5e
from fmlog.robot.ik import IkConfig
from fmlog.render import RenderConfig, render
from fmlog.scene.types import Problem
from fmlog.record import topics as tp
from fmlog.record.protocol import RecorderProtocol
from fmlog.seed import SeedCondition, SeedResult, make_initializer
from fmlog.seed.registry import initializer_spec
from fmlog.segment import SegmentConfig, segment


@dataclass(frozen=True)
class PlanConfig:
    """Everything one `fmlog plan` run depends on (recorded as run metadata)."""

    init: str = "linear-batch"
    num_seeds: int = 10
    iterations: int = 25
    camera: int = 0  # the view the planner perceives from (all cameras are rendered and recorded)
    perception_cameras: int = 1  # views fused by the reconstruction: camera, camera + 1, ... (1 = the paper's setting)
    run_seed: int = 0
    checkpoint_dir: str | None = None  # None: the checkpoints shipped in fmlog/seed/checkpoints
    device: str = "cpu"
    record_stride: int = 5  # trajectories every n-th optimizer iteration (costs: every iteration)
    render: RenderConfig = RenderConfig()
    segment: SegmentConfig = SegmentConfig()
    reconstruct: ReconstructConfig = ReconstructConfig()
    optimize: OptimizeConfig = OptimizeConfig()
    check: CheckConfig = CheckConfig()
    num_goals: int = 4  # a goal_pose problem: at most this many distinct IK goals, the seeds split among them
    ik: IkConfig = IkConfig()

    def __post_init__(self):
        try:
            initializer_spec(self.init)
        except ConfigError as err:
            raise ConfigError(f"PlanConfig.init: {err}", field="PlanConfig.init") from None
        _need_int(self, "num_seeds", 1, MAX_SEEDS)
        _need_int(self, "iterations", 0, MAX_ITERATIONS)
        _need_int(self, "run_seed", 0, MAX_SEED)
        _need_int(self, "record_stride", 1)
        _need_int(self, "camera", 0)
        _need_int(self, "num_goals", 1)
        _need_int(self, "perception_cameras", 1, 6)
        if self.camera >= self.render.num_cameras:
            raise ConfigError(f"PlanConfig.camera = {self.camera}: allowed 0..{self.render.num_cameras - 1} "
                              f"(render.num_cameras = {self.render.num_cameras})", field="PlanConfig.camera")

    def optimizer_config(self, snapshot_iterations: tuple[int, ...] = ()) -> OptimizeConfig:
        """The optimizer config a plan runs (and a replay re-runs): the run's budget and device, every
        iteration kept in the history; snapshots do not change the result."""
        return dataclasses.replace(self.optimize, iterations=self.iterations, record_stride=1,
                                   snapshot_iterations=snapshot_iterations, device=self.device)


def _need_int(config, name: str, low: int, high: int | None = None) -> None:
    """ConfigError naming `<Config>.<name>` unless that field is an int in low..high."""
    v = getattr(config, name)
    field = f"{type(config).__name__}.{name}"
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise ConfigError(f"{field} = {v!r}: must be an integer >= {low}", field=field)
    if high is not None and v > high:
        raise ConfigError(f"{field} = {v!r}: must be an integer <= {high:,} (a bound on what one run allocates)",
                          field=field)


@dataclass
class Perception:
    """What the planner knows of the scene: the labelled cloud (N, 4) and the collision field."""

    points: np.ndarray
    sdf: object  # fmlog.field.VoxelSdf
    times_s: dict[str, float] = field(default_factory=dict)
    mesh: object = None  # trimesh.Trimesh of the reconstructed obstacle surface (base frame [m]), or None


@dataclass
class BudgetOutcome:
    """Ground truth of every seed after `budget` optimizer iterations (0 = the seeds themselves)."""

    budget: int
    feasible: np.ndarray  # (S,) bool
    best_seed: int
    optimize_time_s: float
    verdicts: list

    @property
    def success(self) -> bool:
        return bool(self.feasible.any())


@dataclass
class PlanOutcome:
    init: str
    success: bool
    best_seed: int
    seeds_rad: np.ndarray  # (S, T, D)
    trajectories_rad: np.ndarray  # (S, T, D) optimized
    feasible: np.ndarray  # (S,) ground truth
    verdicts: list
    times_s: dict[str, float]
    optimize_result: object = None
    by_budget: dict[int, BudgetOutcome] = field(default_factory=dict)
    goals_rad: np.ndarray | None = None  # (G, 6) the goal configurations planned to
    seed_goal: np.ndarray | None = None  # (S,) int: the goal of each seed

    def reached_goal(self, budget: int | None = None) -> int:
        """Index into goals_rad of the best feasible seed's goal at `budget` (default: the final), -1 if none."""
        bo = self.by_budget[max(self.by_budget) if budget is None else budget]
        return int(self.seed_goal[bo.best_seed]) if bo.success and self.seed_goal is not None else -1

    def row(self) -> PlanRow:
        t = self.times_s
        return PlanRow(self.init, self.success, self.best_seed, int(len(self.feasible)), int(self.feasible.sum()),
                       t["render"], t["segment"], t["reconstruct"], t["seed"], t["optimize"], t["check"])

    def summary(self) -> dict:
        return self.row().summary()


def ee_paths(q_rad: np.ndarray) -> np.ndarray:
    """(S, T, D) [rad] -> (S, T, 3) float32 tool0 positions [m], as recorded beside trajectories."""
    return load_ur5e().tool_positions(q_rad).astype(np.float32)


def perception_cameras(config: PlanConfig, num_rendered: int) -> list[int]:
    """The camera indices perception fuses: `config.camera` and the next `config.perception_cameras - 1` (cyclic)."""
    return [(config.camera + i) % num_rendered for i in range(min(config.perception_cameras, num_rendered))]


def _robot_configurations(problem: Problem, goals_rad) -> np.ndarray:
    """(F, 6) [rad]: the start and every goal the robot is known to stand at (its volume there is free)."""
    goals = goals_rad if goals_rad is not None else problem.goal_rad
    q = [np.asarray(problem.start_rad, dtype=np.float64)[None]]
    if goals is not None:
        q.append(np.asarray(goals, dtype=np.float64).reshape(-1, 6))
    return np.concatenate(q)


def perceive(problem: Problem, config: PlanConfig, rec: RecorderProtocol, seeds: StageSeeds,
             cameras: int | None = None, goals_rad=None) -> Perception:
    """Render the cameras, segment the perceived views, reconstruct the collision field from them.

    `config.camera`'s labelled cloud conditions the seeds; the reconstruction fuses
    `config.perception_cameras` views (1: the paper's setting) and frees the robot's volume at the
    start and at the goals: goals_rad (G, 6) [rad] (a pose goal's IK goals), else problem.goal_rad.
    `cameras` overrides the number of rendered cameras.
    """
    times = {}
    n_render = config.render.num_cameras if cameras is None else cameras
    rcfg = dataclasses.replace(config.render, num_cameras=max(n_render, config.perception_cameras))
    with rec.stage("render"):
        rendered = render(problem, rcfg, seeds.numpy("render"))
        times["render"] = rendered.time_s
        for i, v in enumerate(rendered.views):
            rec.camera(i, v.depth_m, v.segmentation, v.K, v.T_base_cam)
        rec.metrics("render", rendered.summary())
    used = perception_cameras(config, len(rendered.views))
    with rec.stage("segment"):
        segs = [segment(rendered.views[c].depth_m, rendered.views[c].segmentation, rendered.views[c].K,
                        rendered.views[c].T_base_cam, problem.start_rad, config.segment, seeds.numpy("segment"),
                        camera=f"camera {c}") for c in used]
        times["segment"] = sum(s.time_s for s in segs)
        seg = segs[0]
        rec.points(tp.PERCEPTION_POINTS_FULL, seg.xyz_m, seg.labels, camera=config.camera)
        rec.points(tp.PERCEPTION_POINTS, seg.points[:, :3], seg.points[:, 3].astype(np.int32))
        rec.metrics("segment", seg.summary())
    with rec.stage("reconstruct"):
        views = [ObservedView(rendered.views[c].depth_m, rendered.views[c].K, rendered.views[c].T_base_cam,
                              s.obstacle_xyz_m, name=f"camera {c}") for c, s in zip(used, segs)]
        rc = reconstruct(views, config.reconstruct, robot_q_rad=_robot_configurations(problem, goals_rad))
        times["reconstruct"] = rc.time_s
        for text in rc.warnings:  # a view the mesh left out, or no mesh at all: the plan goes on
            rec.log(text, "WARNING")
        if len(rc.mesh_triangles):
            rec.mesh(tp.PERCEPTION_MESH, rc.mesh_vertices_m, rc.mesh_triangles)
        space = rc.sdf.unknown_space  # the never-seen space, when reconstructed: replay needs it too
        extra = {} if space is None else {"unknown_origin_m": space.unknown.origin_m, "unknown_m": space.unknown.sdf_m,
                                          "hidden_m": space.hidden.sdf_m}
        rec.arrays(tp.PERCEPTION_SDF, {"voxel_m": float(rc.sdf.voxel_m),
                                       **({} if space is None else {"unknown_voxel_m": space.unknown.voxel_m})},
                   origin_m=np.asarray(rc.sdf.origin_m, dtype=np.float64), sdf_m=np.asarray(rc.sdf.sdf_m, dtype=np.float32),
                   **extra)
        rec.metrics("reconstruct", rc.summary())
    return Perception(points=seg.points.astype(np.float32), sdf=rc.sdf, times_s=times, mesh=rc.mesh)


def _goal_groups(problem: Problem, goals) -> tuple[np.ndarray, tuple[int, ...] | None]:
    """(G, 6) goal configurations and seeds per goal (None: all seeds to the one goal_rad)."""
    if goals is None:
        if problem.goal_rad is None:
            raise PlanningError(f"{problem.problem_id}: a goal_pose problem needs its goals resolved "
                                "(fmlog.plan.pose_goal.resolve_goal_pose) before seeding")
        return np.asarray(problem.goal_rad, dtype=np.float64)[None], None
    return np.asarray(goals.goals_rad, dtype=np.float64), tuple(goals.seed_counts)


def _seed_all(init, problem, perception, config, goals_rad, counts, generator, draw=None) -> tuple[list, SeedResult]:
    """Seeds per goal, drawn in goal order from one generator: [(S_g, T, D) torch], and all as one SeedResult.

    draw: seeds drawn per goal instead of S_g (`fm-K-selN`: N, of which `select_seeds` keeps S_g)."""
    results = []
    for g, goal in enumerate(goals_rad):
        cond = SeedCondition(np.asarray(problem.start_rad), goal, perception.points)
        want = config.num_seeds if counts is None else counts[g]
        results.append(init.sample(cond, want if draw is None else max(draw, want), generator))
    groups = [sr.trajectories_rad.float() for sr in results]
    if len(results) == 1:
        return groups, results[0]
    return groups, SeedResult(torch.cat(groups), sum(sr.time_s for sr in results), results[0].name)


def seed_and_optimize(problem: Problem, perception: Perception, config: PlanConfig, rec: RecorderProtocol,
                      seeds: StageSeeds, initializer=None, budgets=None, goals=None) -> PlanOutcome:
    """Seed with `config.init`, optimize on the perceived field, check every seed on the true scene.

    budgets: iteration counts (each <= config.iterations) at which the state is also checked, read off
    the one run (the optimizer's schedule does not depend on its budget, so this equals separate runs).
    goals: a `pose_goal.GoalSet` (several goal configurations of a pose goal, the seeds split among
    them; each group is optimized towards its goal and checked against it), None: `problem.goal_rad`.
    """
    init = initializer or make_initializer(config.init, checkpoint_dir=config.checkpoint_dir, device=config.device)
    times = dict(perception.times_s)
    goals_rad, counts = _goal_groups(problem, goals)
    select = initializer_spec(config.init).select
    with rec.stage("seed"):
        groups, sr = _seed_all(init, problem, perception, config, goals_rad, counts, seeds.torch("seed"), draw=select)
        times["seed"] = sr.time_s
        if select is not None:
            groups, score_s = select_seeds(groups, problem.start_rad, goals_rad, perception.sdf, config, counts)
            times["seed"] += score_s  # fm-K-selN's seeding time includes the scoring
            sr = SeedResult(torch.cat(groups), times["seed"], sr.name)
        seed_goal = np.concatenate([np.full(len(q), g) for g, q in enumerate(groups)])  # (S,) goal of each seed
        q0 = torch.cat(groups).detach().cpu().float().numpy()
        rec.trajectories(tp.SEED_TRAJECTORIES, q0, ee_paths(q0), init=config.init)
        inputs = PlanInputs(config.init, seeds.as_dict(), tuple(counts) if counts is not None else None,
                            np.asarray(problem.start_rad), goals_rad, seed_goal, perception.points, q0)
        rec.arrays(tp.PLAN_INPUTS, inputs.attrs(), **inputs.arrays())
        rec.metrics("seed", sr.summary())
    budgets = sorted(set(budgets or ()) | {config.iterations})
    if budgets[0] < 0 or budgets[-1] != config.iterations:
        raise PlanningError(f"budgets {budgets}: each must lie in 0..{config.iterations} (PlanConfig.iterations)")
    opt_cfg = config.optimizer_config(tuple(b for b in budgets if 0 < b < config.iterations))
    with rec.stage("optimize"):
        res = optimize_groups(groups, problem.start_rad, goals_rad, perception.sdf, opt_cfg, seeds.torch("optimize"))
        times["optimize"] = res.time_s
        for h in res.history.cpu():  # one host copy of the whole history
            q = None
            if h.q is not None and h.iteration % max(1, config.record_stride) == 0:
                q = h.q.float().numpy()
            rec.iterate(h.iteration, h.cost.numpy(), {k: v.numpy() for k, v in h.terms.items()}, q)
        q1 = res.trajectories_rad.detach().cpu().float().numpy()
        rec.trajectories(tp.OPTIMIZE_RESULT, q1, ee_paths(q1), init=config.init, best_seed=int(res.best_index))
        rec.metrics("optimize", res.summary())
    with rec.stage("check"):
        t0 = time.perf_counter()
        memo: dict = {}  # a trajectory checked at one budget is not checked again at another (the same verdict)
        by_budget = {b: _check_budget(problem, config, rec, times, res, q0, q1, b, goals_rad, seed_goal, memo)
                     for b in budgets}
        times["check"] = time.perf_counter() - t0
    final = by_budget[config.iterations]
    outcome = PlanOutcome(config.init, final.success, final.best_seed, q0, q1, final.feasible, final.verdicts, times,
                          res, by_budget, goals_rad, seed_goal)
    rec.metrics(PlanRow.STAGE, outcome.summary())
    return outcome


SELECTION_TERMS = ("collision", "self_collision", "limits")  # what fm-K-selN ranks its drawn seeds by


def select_seeds(groups, start_rad, goals_rad, field, config: PlanConfig, counts) -> tuple[list, float]:
    """`fm-K-selN`: per goal group, the S_g drawn seeds (of N) with the lowest collision +
    self-collision + limit cost on the perceived field (the optimizer's own cost model, read with 0
    iterations). groups: [(N, T, D) torch] -> ([(S_g, T, D)], scoring wall time [s])."""
    t0 = time.perf_counter()
    score_cfg = dataclasses.replace(config.optimizer_config(), iterations=0)
    start = torch.as_tensor(np.array(start_rad), dtype=torch.float32)  # a copy: replay reads start_rad read-only
    kept = []
    for g, (q, goal) in enumerate(zip(groups, goals_rad)):
        res = optimize(q, start, torch.as_tensor(np.array(goal), dtype=torch.float32), field, score_cfg, None)
        score = sum(res.terms[k].detach().cpu() for k in SELECTION_TERMS)  # (N,)
        want = config.num_seeds if counts is None else counts[g]
        order = torch.argsort(score, stable=True)[:want]
        kept.append(q[order.to(q.device)])
    return kept, time.perf_counter() - t0


def optimize_groups(groups, start_rad, goals_rad, field, opt_cfg, generator):
    """One optimizer run per goal group (seeds (S_g, T, D) towards goals_rad[g]), read as one result.

    The runs draw from one generator in goal order (one group: exactly the single-goal run)."""
    start = torch.as_tensor(np.array(start_rad), dtype=torch.float32)  # a copy: replay reads start_rad read-only
    return concat_results([optimize(q, start, torch.as_tensor(np.array(goal), dtype=torch.float32), field, opt_cfg,
                                    generator) for q, goal in zip(groups, goals_rad)])


def _check_budget(problem, config, rec: RecorderProtocol, times, res, q0, q1, b, goals_rad,
                  seed_goal, memo: dict | None = None) -> BudgetOutcome:
    """Ground truth of every seed at budget b, each against its own goal; recorded. memo: verdicts already
    found for this problem, by (trajectory bytes, goal index): `check` is deterministic, so a trajectory that
    recurs (the same best iterate at two budgets, identical seeds) takes its verdict from there."""
    if b == config.iterations:
        q, cost, t_opt = q1, res.cost, res.time_s
    elif b == 0:
        q, cost, t_opt = q0, None, 0.0
    else:
        snap = res.snapshots[b]
        q, cost, t_opt = snap.trajectories_rad.detach().cpu().float().numpy(), snap.cost, snap.elapsed_s
    memo = {} if memo is None else memo
    verdicts = []
    for traj, g in zip(q, seed_goal):  # each seed: its goal
        traj = traj.astype(np.float64)
        key = (traj.tobytes(), traj.shape, int(g))
        if key not in memo:
            memo[key] = check(problem, traj, config.check, goal_rad=goals_rad[g])
        verdicts.append(memo[key])
    feasible = np.array([v.feasible for v in verdicts], dtype=bool)
    cost = np.zeros(len(q)) if cost is None else cost.detach().cpu().numpy()
    best = int(np.flatnonzero(feasible)[np.argmin(cost[feasible])]) if feasible.any() else int(np.argmin(cost))
    rec.arrays(tp.CHECK_VERDICT, {"init": config.init, "budget": b, "best_seed": best,
                                  "reached_goal": int(seed_goal[best]) if feasible.any() else -1,
                                  "verdicts": [v.summary() for v in verdicts]}, feasible=feasible)
    row = CheckRow(config.init, b, bool(feasible.any()), int(feasible.sum()), times["seed"], t_opt, times["seed"] + t_opt)
    rec.metrics(row.STAGE, row.summary())
    return BudgetOutcome(b, feasible, best, t_opt, verdicts)
