"""What perception costs the planner: the same problems planned on the perceived field and on the truth.

    OMP_NUM_THREADS=1 PYTHONPATH=. .venv/bin/python benchmarks/bench_perception_gap.py \
        --per-env 4 --out recordings/gap_after.jsonl
    .venv/bin/python benchmarks/bench_perception_gap.py --compare recordings/gap_before.jsonl recordings/gap_after.jsonl
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_perception_gap.py --where-lost recordings/gap_after.jsonl --init fm-2

For `--per-env` problems of each env (`sample_problem(env, seed)`, seeds from `--first-seed`), the
problem is perceived as `fmlog eval` perceives it (`perceive` at 160x120, camera 0, the eval's
per-problem stage seeds); then `linear-batch` and `fm-2` (10 seeds each, the shipped checkpoints)
are seeded once and optimized for 100 iterations on (a) the perceived field and (b) the true
primitives (`PrimitiveSdf`), with the same seeds; every seed is judged by the ground-truth checker
at 5 / 25 / 100 iterations. Per problem it also measures, from the perceived field alone:

- false-free: the share of the true obstacle surface (points sampled 1 per cm^2) farther than 2 cm
  outside the perceived occupancy (perceived distance > 2 cm), among the points inside camera 0's
  image ("frustum") and among those the camera actually sees (their depth matches the depth image
  within 2 cm: "visible");
- false-occupied: within 30 cm of the start and of the goal tool0 position, the volume [L] (1 cm
  lattice) that the perceived field calls occupied (distance < 0) while the truth is free;
- robot spheres: of the optimizer's obstacle spheres at start and goal that clear the truth by
  more than 1 cm, the share that penetrate the perceived field (distance(centre) < radius);
- ground-truth collisions: seeds the checker finds hitting an obstacle (self-collisions excluded);
- the perception stage times (segment, reconstruct and its parts).

Each problem is one JSON line in `--out` (the run is resumable: finished problems are skipped).
`--compare A B` pairs two such files by problem and prints the exact McNemar test of the perceived
success at every (initializer, budget). `--where-lost FILE` re-plans the problems an initializer
solves on the truth but not on the perceived field and says where each colliding seed's contact
with the true obstacle lies for camera 0 (seen, hidden by the robot or by an obstacle, outside the
image); `--seeds-hit FILE` re-plans the same problems and counts the seeds that hit an obstacle
before any optimization, and after it on either field. `--oracle hidden|unknown|all|all-in-robot` (with `--fields
perceived`) adds the true obstacles to the perceived occupancy inside the space the robot hides, or
inside all the space no view proves free, or everywhere ("all": the cost of the voxel field itself):
what a perfect completion of that space would buy. The script uses only `perceive` / `seed_and_optimize`, so
it runs unchanged against older code (`PYTHONPATH=<old checkout>`).

`--set NAME=VALUE` overrides a ReconstructConfig field, `--opt NAME=VALUE` an OptimizeConfig field of
every plan (issue 29's unknown space: `--set unknown_space=true --opt unknown_weight=200 --opt
hidden_weight=800`); `--fields perceived` plans on the perceived field only, for a change that cannot
reach the true primitives (the unknown-space cost: they have no unknown space), and `--compare`
then takes the true field's plans from the other file.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from fmlog.record import NullRecorder

BUDGETS = (5, 25, 100)
INITS = ("linear-batch", "fm-2")
SURFACE_GAP_M = 0.02
NEAR_M = 0.30
LATTICE_M = 0.01


class CaptureRecorder(NullRecorder):
    """A recorder that keeps the camera views and stage summaries `perceive` hands it (nothing written;
    every other call of `RecorderProtocol` is NullRecorder's no-op)."""

    def __init__(self):
        self.views, self.segmentations, self.summaries = {}, {}, {}

    def camera(self, i, depth_m, segmentation, K, T_base_cam) -> None:
        self.views[i] = (np.asarray(depth_m), np.asarray(K), np.asarray(T_base_cam))
        self.segmentations[i] = np.asarray(segmentation)

    def metrics(self, stage, summary) -> None:
        self.summaries[stage] = dict(summary)


def surface_points(obstacles, rng: np.random.Generator, per_m2: float = 1e4) -> np.ndarray:
    """(P, 3) [m] points sampled uniformly on the primitives' surfaces (about per_m2 per m^2)."""
    import trimesh

    out = []
    for ob in obstacles:
        if ob.kind == "box":
            m = trimesh.creation.box(extents=ob.size_m)
        elif ob.kind == "cylinder":
            m = trimesh.creation.cylinder(radius=ob.size_m[0], height=ob.size_m[1], sections=48)
        else:
            m = trimesh.creation.icosphere(subdivisions=3, radius=ob.size_m[0])
        m.apply_transform(ob.T_base_obstacle())
        n = max(8, int(m.area * per_m2))
        pts, _ = trimesh.sample.sample_surface(m, n, seed=int(rng.integers(2**31)))
        out.append(np.asarray(pts))
    return np.concatenate(out)


def query(field, points_m: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return field.query(torch.as_tensor(points_m, dtype=torch.float32)).numpy().astype(np.float64)


def false_free(problem, field, view, rng) -> dict:
    """Share of the true surface > 2 cm outside the perceived occupancy, in camera 0's frustum / seen by it."""
    depth, K, T = view
    pts = surface_points(problem.obstacles, rng)
    p_cam = (pts - T[:3, 3]) @ T[:3, :3]  # (P, 3) camera frame
    z = p_cam[:, 2]
    H, W = depth.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor(K[0, 0] * p_cam[:, 0] / z + K[0, 2]).astype(np.int64)
        v = np.floor(K[1, 1] * p_cam[:, 1] / z + K[1, 2]).astype(np.int64)
    frustum = (z > 0.05) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    seen = frustum.copy()
    seen[frustum] = np.abs(depth[v[frustum], u[frustum]] - z[frustum]) <= SURFACE_GAP_M
    free = query(field, pts) > SURFACE_GAP_M
    return {"false_free_frustum": float(free[frustum].mean()) if frustum.any() else math.nan,
            "false_free_visible": float(free[seen].mean()) if seen.any() else math.nan,
            "surface_points_visible": int(seen.sum())}


def false_occupied(problem, field) -> dict:
    """Perceived-occupied but truly free volume [L] within 30 cm of the start and goal tool0 positions."""
    from fmlog.field import PrimitiveSdf
    from fmlog.robot import load_ur5e

    robot, truth = load_ur5e(), PrimitiveSdf(problem.obstacles)
    r = np.arange(-NEAR_M, NEAR_M + 1e-9, LATTICE_M)
    ball = np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    ball = ball[np.linalg.norm(ball, axis=1) <= NEAR_M]
    out = {}
    for name, q in (("start", problem.start_rad), ("goal", problem.goal_rad)):
        pts = ball + robot.fk(np.asarray(q, dtype=np.float64))[:3, 3]
        occ = query(field, pts) < 0.0
        true_free = query(truth, pts) > 0.0
        out[f"false_occupied_{name}_l"] = float((occ & true_free).sum() * LATTICE_M**3 * 1e3)
        out[f"perceived_occupied_{name}_l"] = float(occ.sum() * LATTICE_M**3 * 1e3)
    return out


def sphere_penetration(problem, field) -> dict:
    """Of the obstacle spheres at start and goal clear of the truth by > 1 cm: how many penetrate the perceived field."""
    from fmlog.field import PrimitiveSdf
    from fmlog.robot import load_ur5e

    robot, truth = load_ur5e(), PrimitiveSdf(problem.obstacles)
    keep = np.isin(robot.sphere_link_index, robot.obstacle_links)
    sph = robot.spheres(np.stack([problem.start_rad, problem.goal_rad]).astype(np.float64))[:, keep].reshape(-1, 4)
    clear = query(truth, sph[:, :3]) - sph[:, 3] > 0.01
    pen = query(field, sph[:, :3]) - sph[:, 3] < 0.0
    return {"spheres_clear": int(clear.sum()), "spheres_penetrating": int((pen & clear).sum())}


def plan_both(problem, perception, seeds, initializers, cameras, opt_overrides=None, fields=("perceived", "true")) -> dict:
    """Success, feasible and obstacle-collision counts per (field, init, budget)."""
    import dataclasses

    from fmlog.field import PrimitiveSdf
    from fmlog.plan.plan import Perception, PlanConfig, seed_and_optimize

    every = {"perceived": perception,
             "true": Perception(points=perception.points, sdf=PrimitiveSdf(problem.obstacles), times_s=dict(perception.times_s))}
    out = {}
    for init, initializer in initializers.items():
        cfg = PlanConfig(init=init, num_seeds=10, iterations=max(BUDGETS))
        if opt_overrides:
            cfg = dataclasses.replace(cfg, optimize=dataclasses.replace(cfg.optimize, **opt_overrides))
        for fname, perc in ((f, every[f]) for f in fields):
            res = seed_and_optimize(problem, perc, cfg, CaptureRecorder(), seeds, initializer=initializer, budgets=BUDGETS)
            for b in BUDGETS:
                bo = res.by_budget[b]
                hits = sum(1 for v in bo.verdicts if not v.collision_free and not str(v.obstacle).startswith("self"))
                out[f"{fname}/{init}/{b}"] = {"success": bo.success, "feasible": int(bo.feasible.sum()), "obstacle_hits": hits}
    return out


def perceive_problem(env: int, seed: int, cameras: int, overrides: dict, oracle: str | None = None):
    """(problem, stage seeds, Perception, CaptureRecorder) of (env, seed), perceived as `fmlog eval` does
    (with `oracle`, under `oracle_occupancy(oracle, problem.obstacles)`)."""
    import contextlib

    import dataclasses

    from fmlog.batch.expert_problem import problem_seed
    from fmlog.plan.plan import PlanConfig, perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.render import RenderConfig
    from fmlog.scene import sample_problem

    if "in_collision" in inspect.signature(sample_problem).parameters:  # newer sampler: rejects colliding poses
        from fmlog.check import configs_in_collision

        problem = sample_problem(env, seed, in_collision=configs_in_collision)
    else:
        problem = sample_problem(env, seed)
    seeds = StageSeeds.derive(problem_seed(env, seed))
    cfg = PlanConfig(render=RenderConfig(width=160, height=120, num_cameras=max(1, cameras)))
    if cameras > 1:
        cfg = dataclasses.replace(cfg, perception_cameras=cameras)
    if overrides:
        cfg = dataclasses.replace(cfg, reconstruct=dataclasses.replace(cfg.reconstruct, **overrides))
    rec = CaptureRecorder()
    with oracle_occupancy(oracle, problem.obstacles) if oracle else contextlib.nullcontext():
        perception = perceive(problem, cfg, rec, seeds)
    return problem, seeds, perception, rec


def lost_rows(path: Path, init: str, budget: int) -> list[dict]:
    """The rows of `path` whose problem `init` solves at `budget` on the truth but not on the perceived field."""
    return [r for r in load_rows(path) if r["plans"][f"true/{init}/{budget}"]["success"]
            and not r["plans"][f"perceived/{init}/{budget}"]["success"]]


def where_lost(path: Path, init: str, budget: int, cameras: int, overrides: dict) -> None:
    """For the problems of `path` that `init` solves at `budget` on the truth but not on the perceived
    field: re-plan on the perceived field and, for every seed that hits an obstacle, find the contact
    point on the true obstacle at its first colliding waypoint and say where it lies for camera 0:
    behind the camera, outside its image, seen (depth within 3 cm), or hidden, and by what (the
    segmentation's label at that pixel: robot / obstacle); plus the perceived distance there and how
    near the robot's spheres at start and goal it is."""
    import collections

    from fmlog.field import PrimitiveSdf
    from fmlog.plan.plan import PlanConfig, seed_and_optimize
    from fmlog.robot import load_ur5e
    from fmlog.seed import make_initializer

    rows = lost_rows(path, init, budget)
    initializer, robot, total = make_initializer(init), load_ur5e(), collections.Counter()
    print(f"{len(rows)} problems of {path} solved by {init} at {budget} iterations on the truth only")
    for r in rows:
        problem, seeds, perception, rec = perceive_problem(r["env"], r["seed"], cameras, overrides)
        depth, K, T = rec.views[0]
        labels = rec.segmentations[0]
        truth = PrimitiveSdf(problem.obstacles)
        res = seed_and_optimize(problem, perception, PlanConfig(init=init, num_seeds=10, iterations=budget),
                                CaptureRecorder(), seeds, initializer=initializer, budgets=(budget,))
        q = res.trajectories_rad
        kinds = collections.Counter()
        for s, v in enumerate(res.by_budget[budget].verdicts):
            if v.collision_free or str(v.obstacle).startswith("self"):
                continue
            sph = robot.spheres(q[s, int(np.floor(float(v.first_bad_index)))].astype(np.float64))  # (K, 4)
            c = sph[int(np.argmin(query(truth, sph[:, :3]) - sph[:, 3])), :3]
            h = 1e-3
            grad = np.array([(query(truth, (c + h * e)[None]) - query(truth, (c - h * e)[None]))[0] / (2 * h)
                             for e in np.eye(3)])
            p = c - query(truth, c[None])[0] * grad / max(np.linalg.norm(grad), 1e-9)  # on the true surface
            pc = (p - T[:3, 3]) @ T[:3, :3]
            u = int(np.floor(K[0, 0] * pc[0] / pc[2] + K[0, 2])) if pc[2] > 0.05 else -1
            w = int(np.floor(K[1, 1] * pc[1] / pc[2] + K[1, 2])) if pc[2] > 0.05 else -1
            if pc[2] <= 0.05:
                kind = "behind the camera"
            elif not (0 <= u < depth.shape[1] and 0 <= w < depth.shape[0]):
                kind = "outside the image"
            elif abs(depth[w, u] - pc[2]) <= 0.03:
                kind = "seen"
            elif depth[w, u] < pc[2]:
                kind = "hidden by " + {1: "the robot", 2: "an obstacle"}.get(int(labels[w, u]), f"label {int(labels[w, u])}")
            else:
                kind = "in front of the measured depth"
            near = min(np.linalg.norm(robot.spheres(np.asarray(x, np.float64))[:, :3] - p, axis=1).min()
                       for x in (problem.start_rad, problem.goal_rad))
            kinds[kind] += 1
            total.update({kind: 1, "seeds hitting": 1, "perceived free at the contact": int(query(perception.sdf, p[None])[0] > 0),
                          "within 15 cm of the robot at start or goal": int(near < 0.15)})
        print(f"  {r['problem_id']}: {dict(kinds)}", flush=True)
    print({k: int(v) for k, v in total.items()})


def seeds_hit(path: Path, init: str, budget: int, cameras: int, overrides: dict) -> None:
    """For the problems of `path` that `init` solves at `budget` on the truth but not on the perceived field:
    plan again at 0 and `budget` iterations on both fields and count, over the seeds, those that hit a true
    obstacle (self-collisions excluded) before any optimization and after it. A perceived plan's colliding
    seed whose own seed was clear is one the optimizer moved into the obstacle (a trust region near the
    seed could keep it out); one whose seed already hit is one the perceived field gave no reason to leave."""
    import collections

    from fmlog.field import PrimitiveSdf
    from fmlog.plan.plan import Perception, PlanConfig, seed_and_optimize
    from fmlog.seed import make_initializer

    rows = lost_rows(path, init, budget)
    initializer, total = make_initializer(init), collections.Counter()
    print(f"{len(rows)} problems of {path} solved by {init} at {budget} iterations on the truth only")
    for r in rows:
        problem, seeds, perception, _ = perceive_problem(r["env"], r["seed"], cameras, overrides)
        truth = Perception(points=perception.points, sdf=PrimitiveSdf(problem.obstacles), times_s=dict(perception.times_s))
        hits = {}
        for name, perc in (("perceived", perception), ("true", truth)):
            res = seed_and_optimize(problem, perc, PlanConfig(init=init, num_seeds=10, iterations=budget),
                                    CaptureRecorder(), seeds, initializer=initializer, budgets=(0, budget))
            for b in (0, budget):
                hits[name, b] = [not v.collision_free and not str(v.obstacle).startswith("self")
                                 for v in res.by_budget[b].verdicts]
        seed, p, t = hits["perceived", 0], hits["perceived", budget], hits["true", budget]
        row = {"seeds": len(seed), "seed hits": sum(seed), f"hits after {budget} perceived": sum(p),
               f"hits after {budget} true": sum(t), "perceived hits whose seed hit": sum(a and b for a, b in zip(p, seed)),
               "perceived hits whose seed was clear": sum(a and not b for a, b in zip(p, seed))}
        total.update(row)
        print(f"  {r['problem_id']}: {row}", flush=True)
    print({k: int(v) for k, v in total.items()})


ORACLE_SPACES = ("hidden", "unknown", "all", "all-in-robot")


def oracle_occupancy(space: str, obstacles):
    """A context manager under which `reconstruct` adds the *true* obstacles (primitives) to its occupancy
    inside `space`: "hidden", the voxels the robot hides from some view and no view proves free, "unknown",
    every voxel no view proves free (`fmlog.reconstruct.unknown.unknown_masks`), or "all", the whole grid
    (the robot's known volume stays free in each). What a perfect completion of that space could buy: the
    bound on a learned prior (issue 29, item 2); "all" is what the voxel field itself costs (its 3 cm grid,
    the robot's freed volume), and "all-in-robot" adds the truth inside the robot's freed volume at start
    and goal too. A benchmark-only experiment: it wraps the reconstruction's occupancy step."""
    import contextlib
    import sys

    from fmlog.field import PrimitiveSdf
    from fmlog.reconstruct.carve import robot_volume, voxel_centres
    from fmlog.reconstruct.unknown import unknown_masks

    module = sys.modules["fmlog.reconstruct.reconstruct"]
    original = module._occupancy

    def with_truth(views, spheres, config):
        occ, *rest = original(views, spheres, config)
        if space in ("hidden", "unknown"):
            unknown, hidden = unknown_masks(views, spheres, config.origin_m, config.voxel_m, config.shape,
                                            config.robot_clearance_m)
            mask = hidden if space == "hidden" else unknown
        else:
            mask = np.ones(config.shape, dtype=bool)
            if spheres is not None and space == "all":
                mask &= ~robot_volume(spheres, config.robot_clearance_m, config.origin_m, config.voxel_m, config.shape)
        centres = voxel_centres(tuple(config.origin_m), config.voxel_m, tuple(config.shape))
        truth = (query(PrimitiveSdf(obstacles), centres) <= 0.5 * config.voxel_m).reshape(config.shape)
        return (occ | (mask & truth), *rest)

    @contextlib.contextmanager
    def patched():
        module._occupancy = with_truth
        try:
            yield
        finally:
            module._occupancy = original

    return patched()


def measure_problem(env: int, seed: int, initializers: dict, cameras: int, overrides: dict, opt_overrides=None,
                    fields=("perceived", "true"), oracle=None) -> dict:
    problem, seeds, perception, rec = perceive_problem(env, seed, cameras, overrides, oracle)
    row = {"env": env, "seed": seed, "problem_id": problem.problem_id, "cameras": cameras,
           "times_s": {k: v for k, v in perception.times_s.items()},
           "segment": rec.summaries.get("segment", {}), "reconstruct": rec.summaries.get("reconstruct", {})}
    rng = np.random.default_rng(seed)
    row.update(false_free(problem, perception.sdf, rec.views[0], rng))
    row.update(false_occupied(problem, perception.sdf))
    row.update(sphere_penetration(problem, perception.sdf))
    row["plans"] = plan_both(problem, perception, seeds, initializers, cameras, opt_overrides, fields)
    return row


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value for b, c discordant pairs."""
    from scipy.stats import binomtest

    return 1.0 if b + c == 0 else float(binomtest(b, b + c, 0.5).pvalue)


def load_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def report(rows: list[dict]) -> None:
    n = len(rows)
    print(f"{n} problems (envs {sorted({r['env'] for r in rows})})")
    print(f"{'init':14s}{'iters':>6s}{'perceived':>22s}{'true':>22s}{'gap pts':>9s}{'McNemar p':>11s}{'GT hits p/t':>13s}")
    if not all(f"true/{INITS[0]}/{BUDGETS[0]}" in r["plans"] for r in rows):
        print("(planned on the perceived field only: the true-field columns repeat the perceived ones; "
              "`--compare` takes them from the other file)")
    for init in INITS:
        for b in BUDGETS:
            p = [r["plans"][f"perceived/{init}/{b}"] for r in rows]
            t = [r["plans"].get(f"true/{init}/{b}", r["plans"][f"perceived/{init}/{b}"]) for r in rows]
            kp, kt = sum(x["success"] for x in p), sum(x["success"] for x in t)
            lp, hp = wilson(kp, n)
            lt, ht = wilson(kt, n)
            only_t = sum(1 for x, y in zip(p, t) if y["success"] and not x["success"])
            only_p = sum(1 for x, y in zip(p, t) if x["success"] and not y["success"])
            print(f"{init:14s}{b:6d}{100 * kp / n:9.1f}% [{100 * lp:4.1f},{100 * hp:5.1f}]"
                  f"{100 * kt / n:9.1f}% [{100 * lt:4.1f},{100 * ht:5.1f}]{100 * (kt - kp) / n:9.1f}"
                  f"{mcnemar_exact(only_p, only_t):11.3g}{sum(x['obstacle_hits'] for x in p):7d}/{sum(x['obstacle_hits'] for x in t)}")
    ff_f = np.nanmean([r["false_free_frustum"] for r in rows])
    ff_v = np.nanmean([r["false_free_visible"] for r in rows])
    fo = {k: np.mean([r[f"false_occupied_{k}_l"] for r in rows]) for k in ("start", "goal")}
    po = {k: np.mean([r[f"perceived_occupied_{k}_l"] for r in rows]) for k in ("start", "goal")}
    clear, pen = sum(r["spheres_clear"] for r in rows), sum(r["spheres_penetrating"] for r in rows)
    print(f"false-free (true surface > 2 cm outside perceived): frustum {100 * ff_f:.1f} %, visible {100 * ff_v:.1f} %")
    print(f"false-occupied within 30 cm (mean per problem): start {fo['start']:.2f} L of {po['start']:.2f} L perceived, "
          f"goal {fo['goal']:.2f} L of {po['goal']:.2f} L perceived")
    print(f"robot spheres at start/goal clear by > 1 cm penetrating the perceived field: {pen}/{clear} = "
          f"{100 * pen / max(clear, 1):.1f} %")
    def unprefixed(summary: dict, stage: str) -> dict:  # older summaries prefix their keys with the stage
        return {k.removeprefix(f"{stage}_"): v for k, v in summary.items()}

    rec = [unprefixed(r["reconstruct"], "reconstruct") for r in rows]
    seg = [unprefixed(r["segment"], "segment").get("time_s", math.nan) for r in rows]
    keys = sorted({k for r in rec for k in r if k.endswith("_s")})
    parts = "  ".join(f"{k} {1e3 * np.median([r.get(k, math.nan) for r in rec]):.1f}" for k in keys)
    total = [s + r.get("time_s", 0) for s, r in zip(seg, rec)]
    print(f"perception median ms: segment {1e3 * np.nanmedian(seg):.1f}  {parts}  (segment + reconstruct: median "
          f"{1e3 * np.median(total):.1f}, p90 {1e3 * np.percentile(total, 90):.1f}, min {1e3 * np.min(total):.1f})")


def compare(path_a: Path, path_b: Path) -> None:
    a = {r["problem_id"]: r for r in load_rows(path_a)}
    b = {r["problem_id"]: r for r in load_rows(path_b)}
    ids = sorted(set(a) & set(b))
    print(f"paired problems: {len(ids)}  (A = {path_a}, B = {path_b})")
    for i in ids:  # a run planned on the perceived field only: the true field's plans are the other run's
        for x, y in ((a[i], b[i]), (b[i], a[i])):
            for k, v in y["plans"].items():
                if k.startswith("true/") and k not in x["plans"]:
                    x["plans"][k] = v
    for name, rows in (("A", [a[i] for i in ids]), ("B", [b[i] for i in ids])):
        print(f"\n--- {name} ---")
        report(rows)
    print(f"\nperceived success, A vs B (exact McNemar on the {len(ids)} pairs):")
    for init in INITS:
        for bud in BUDGETS:
            k = f"perceived/{init}/{bud}"
            sa = np.array([a[i]["plans"][k]["success"] for i in ids])
            sb = np.array([b[i]["plans"][k]["success"] for i in ids])
            only_a, only_b = int((sa & ~sb).sum()), int((~sa & sb).sum())
            print(f"  {init:14s}@{bud:<3d} A {100 * sa.mean():5.1f}%  B {100 * sb.mean():5.1f}%  "
                  f"A-only {only_a}  B-only {only_b}  p = {mcnemar_exact(only_a, only_b):.3g}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-env", type=int, default=4)
    ap.add_argument("--first-seed", type=int, default=500, help="first scene seed per env (off the dataset seeds)")
    ap.add_argument("--envs", default="1,2,3,4,5,6,7")
    ap.add_argument("--cameras", type=int, default=1, help="views fused by perception (1 = the paper's setting)")
    ap.add_argument("--out", type=Path, default=Path("recordings/perception_gap.jsonl"))
    ap.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"))
    ap.add_argument("--where-lost", type=Path, metavar="FILE",
                    help="where the perceived plans of FILE's problems lost to the truth hit the obstacles (use the "
                         "--cameras / --set of the run that wrote FILE)")
    ap.add_argument("--seeds-hit", type=Path, metavar="FILE",
                    help="for FILE's problems lost to the truth: did the seeds hit the obstacles before optimizing?")
    ap.add_argument("--init", default="fm-2", help="with --where-lost / --seeds-hit")
    ap.add_argument("--budget", type=int, default=25, choices=BUDGETS, help="with --where-lost / --seeds-hit")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a ReconstructConfig field (repeatable; numbers, true/false and strings)")
    ap.add_argument("--opt", action="append", default=[], metavar="NAME=VALUE",
                    help="override an OptimizeConfig field of every plan (repeatable; numbers)")
    ap.add_argument("--oracle", choices=ORACLE_SPACES, default=None,
                    help="add the true obstacles to the perceived occupancy inside this space (the bound on a "
                         "perfect completion of it; use with --fields perceived)")
    ap.add_argument("--fields", default="perceived,true",
                    help="fields planned on (default both; `perceived` alone when a change cannot reach the true "
                         "field, whose plans `--compare` then takes from the other file)")
    args = ap.parse_args(argv)
    if args.compare:
        compare(*args.compare)
        return 0
    from fmlog.seed import make_initializer

    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if value.lower() in ("true", "false"):
            overrides[name] = value.lower() == "true"
        elif name in ("unknown_stride", "min_points", "min_component_faces"):
            overrides[name] = int(value)
        elif name == "shape":  # e.g. 128x128x80 (with voxel_m=0.015: the default grid at half the voxel)
            overrides[name] = tuple(int(v) for v in value.split("x"))
        else:
            try:
                overrides[name] = float(value) if name != "mesh_method" and name != "method" else value
            except ValueError:
                overrides[name] = value
    opt_overrides = {name: float(value) for name, _, value in (item.partition("=") for item in args.opt)}
    fields = tuple(args.fields.split(","))
    if args.where_lost:
        torch.set_num_threads(1)
        where_lost(args.where_lost, args.init, args.budget, args.cameras, overrides)
        return 0
    if args.seeds_hit:
        torch.set_num_threads(1)
        seeds_hit(args.seeds_hit, args.init, args.budget, args.cameras, overrides)
        return 0

    torch.set_num_threads(1)
    initializers = {name: make_initializer(name) for name in INITS}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = {(r["env"], r["seed"]) for r in load_rows(args.out)}
    t0 = time.perf_counter()
    # Round-robin over envs so that a run cut short still covers every env.
    for seed in range(args.first_seed, args.first_seed + args.per_env):
        for env in (int(e) for e in args.envs.split(",")):
            if (env, seed) in done:
                continue
            t = time.perf_counter()
            row = measure_problem(env, seed, initializers, args.cameras, overrides, opt_overrides, fields, args.oracle)
            with args.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"env {env} seed {seed}: {time.perf_counter() - t:.1f} s", flush=True)
    print(f"wall {time.perf_counter() - t0:.0f} s")
    report(load_rows(args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
