"""One expert problem: scene -> RRT-Connect -> B-spline -> optimizer (true obstacles) -> check ->
six cameras rendered and segmented -> one `/dataset/expert` bundle (or a `/dataset/failure`).

The bundle is the problem's commit record: it is a single message written last, so a problem is
either wholly in a recording or not at all.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from fmlog.check import check, configs_in_collision
from fmlog.errors import PerceptionError
from fmlog.expert import plan_expert, smooth_path
from fmlog.expert.validity import SphereValidity
from fmlog.field import PrimitiveSdf
from fmlog.optimize import OptimizeConfig, optimize
from fmlog.plan.plan import ee_paths
from fmlog.batch.presets import GeneratePreset
from fmlog.render import render
from fmlog.robot import load_ur5e
from fmlog.scene import SceneConfig, problem_to_dict, sample_problem
from fmlog.segment import SegmentConfig, segment
from fmlog.record import topics as tp
from fmlog.record.protocol import RecorderProtocol



def problem_seed(env: int, seed: int) -> int:
    """One integer for the RNG streams of problem (env, seed)."""
    return int(env) * 1_000_003 + int(seed)


class _FclValidity:
    def __init__(self, obstacles):
        self.obstacles = obstacles

    def __call__(self, q) -> bool:
        return not bool(configs_in_collision(self.obstacles, np.asarray(q)[None])[0])


def expert_validity(problem, preset: GeneratePreset) -> SphereValidity | None:
    """The expert's sphere checker at the preset's margin, shrunk (down to `preset.min_validity_margin_m`)
    where the start or goal lies closer than that to an obstacle; None if even that cannot admit both."""
    validity = SphereValidity(problem.obstacles, margin_m=preset.validity_margin_m)
    ends = np.stack([problem.start_rad, problem.goal_rad])
    slack = float(validity.obstacle_slack(ends).min())
    if slack < 0:
        margin = preset.validity_margin_m + slack - 1e-4
        if margin < preset.min_validity_margin_m:
            return None
        validity = SphereValidity(problem.obstacles, margin_m=margin)
    return validity if bool(validity.valid(ends).all()) else None


def solve_expert(problem, preset: GeneratePreset, rec: RecorderProtocol):
    """Expert trajectory (T, D) [rad] feasible on the ground truth, or (None, reason). Records stages."""
    robot = load_ur5e()
    times = {}
    with rec.stage("expert"):
        validity = expert_validity(problem, preset)
        motion = lambda a, b: validity.motion_valid(a, b, preset.motion_step_rad)  # noqa: E731
        if validity is None:  # start or goal in self-contact for the sphere model: use fcl itself
            validity, motion = _FclValidity(problem.obstacles), None
        res = plan_expert(problem.start_rad, problem.goal_rad, robot.joint_limits, validity, preset.expert,
                          seed=problem_seed(problem.env, problem.seed), motion_valid=motion)
        rec.metrics("expert", res.summary())
        times["expert_s"] = res.plan_time_s + res.shortcut_time_s
    if not res.solved:
        return None, "expert_failed", times
    with rec.stage("smooth"):
        t0 = time.perf_counter()
        smooth = smooth_path(res.path_rad)
        times["smooth_s"] = time.perf_counter() - t0
    chosen, verdict = _refine_and_check(problem, smooth, preset, rec, times)
    if chosen is None:
        return None, "infeasible_after_refine", times
    return chosen, "", times


def _refine_and_check(problem, smooth: np.ndarray, preset: GeneratePreset, rec: RecorderProtocol, times: dict):
    """Optimize copies of the smoothed path on the true obstacles in chunks of `preset.refine_schedule`
    iterations, each chunk continuing from the last; stop at the first chunk with a seed the
    ground-truth checker accepts (lowest cost first). Falls back to the smoothed path itself."""
    gen = torch.Generator().manual_seed(problem_seed(problem.env, problem.seed))
    start = torch.as_tensor(problem.start_rad, dtype=torch.float32)
    goal = torch.as_tensor(problem.goal_rad, dtype=torch.float32)
    field = PrimitiveSdf(problem.obstacles)
    seeds = torch.as_tensor(smooth, dtype=torch.float32)[None].repeat(preset.refine_seeds, 1, 1)
    times["refine_s"], times["check_s"], times["refine_iterations"] = 0.0, 0.0, 0
    verdict = None
    for k, chunk in enumerate(preset.refine_schedule):
        with rec.stage("refine"):
            out = optimize(seeds, start, goal, field, OptimizeConfig(iterations=chunk), gen)
            times["refine_s"] += out.time_s
            times["refine_iterations"] += chunk
            rec.metrics("refine", out.summary())
            q = out.trajectories_rad.detach().cpu().double().numpy()
            rec.trajectories(tp.EXPERT_REFINED, q.astype(np.float32), ee_paths(q))
        last = k == len(preset.refine_schedule) - 1
        with rec.stage("check"):
            t0 = time.perf_counter()
            candidates = [q[i] for i in np.argsort(out.cost.detach().cpu().numpy())] + ([smooth] if last else [])
            for traj in candidates:
                verdict = check(problem, traj)
                if verdict.feasible:
                    break
            times["check_s"] += time.perf_counter() - t0
            rec.metrics("check", verdict.summary())
        if verdict.feasible:
            return traj, verdict
        seeds = out.trajectories_rad.detach().float()
    return None, verdict


def observe(problem, preset: GeneratePreset, rec: RecorderProtocol, rng: np.random.Generator):
    """Six cameras -> six (N, 4) labelled clouds, with their K and T_base_cam."""
    times = {}
    with rec.stage("render"):
        t0 = time.perf_counter()
        rendered = render(problem, preset.render, rng)
        times["render_s"] = time.perf_counter() - t0
        if preset.record_images:
            for i, v in enumerate(rendered.views):
                rec.camera(i, v.depth_m, v.segmentation, v.K, v.T_base_cam)
        rec.metrics("render", rendered.summary())
    with rec.stage("segment"):
        t0 = time.perf_counter()
        clouds = []
        for i, v in enumerate(rendered.views):
            seg = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, problem.start_rad, SegmentConfig(), rng,
                          camera=f"camera {i}")
            clouds.append(seg.points.astype(np.float32))
            rec.metrics("segment", seg.summary())
        times["segment_s"] = time.perf_counter() - t0
    K = np.stack([v.K for v in rendered.views]).astype(np.float64)
    T = np.stack([v.T_base_cam for v in rendered.views]).astype(np.float64)
    return np.stack(clouds), K, T, times


def generate_one(env: int, seed: int, preset: GeneratePreset, rec: RecorderProtocol) -> dict:
    """Generate, record and return the summary of problem (env, seed)."""
    t0 = time.perf_counter()
    problem = sample_problem(env, seed, in_collision=configs_in_collision, config=SceneConfig(goal_kind=preset.goal_kind))
    sample_s = time.perf_counter() - t0
    with rec.set_problem(problem.problem_id):
        rec.scene(problem)
        traj, reason, times = solve_expert(problem, preset, rec)
        times["sample_s"] = sample_s
        clouds = None
        if traj is not None:
            try:
                clouds, K, T, t_obs = observe(problem, preset, rec, np.random.default_rng(problem_seed(env, seed)))
                times.update(t_obs)
            except PerceptionError as err:
                reason = f"perception: {err}"
        times["total_s"] = time.perf_counter() - t0
        attrs = {"env": env, "seed": seed, "problem_id": problem.problem_id, "reason": reason,
                 "problem": problem_to_dict(problem), **times}
        if clouds is None:
            rec.arrays(tp.DATASET_FAILURE, attrs, start_rad=np.asarray(problem.start_rad), goal_rad=np.asarray(problem.goal_rad))
        else:
            rec.arrays(tp.DATASET_EXPERT, attrs, trajectory_rad=traj.astype(np.float32),
                       start_rad=np.asarray(problem.start_rad, dtype=np.float64),
                       goal_rad=np.asarray(problem.goal_rad, dtype=np.float64),
                       clouds=clouds, K=K, T_base_cam=T)
        summary = {"env": env, "seed": seed, "kept": clouds is not None, "reason": reason, **times}
        rec.metrics("problem", summary)
        rec.flush()
        rec.end_problem(failed=clouds is None)
    return summary
