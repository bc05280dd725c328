"""Confusion of the optimizer's own feasibility estimate with the checker, and success against budget.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_feasibility.py run --per-family 12 --first-seed 60000 \
        --out recordings/bench_feasibility/after.jsonl [--cache recordings/bench_feasibility/perception]
    .venv/bin/python benchmarks/bench_feasibility.py report recordings/bench_feasibility/after.jsonl \
        [--before recordings/bench_feasibility/before.jsonl]

`run`: for `--per-family` fresh problems of every family (`sample_problem(env, seed)`, seeds from
`--first-seed`: 60000+ is in no preset), perceived as `fmlog eval` does (camera 0 at 160x120, the
stage seeds of `problem_seed(env, seed)`; cached as .npz with `--cache`), every initializer of
`--inits` draws its seeds once from the perceived cloud; the same seeds are optimized on both fields,
the perceived `VoxelSdf` and the true primitives (`PrimitiveSdf`), for 100 iterations with snapshots
at 5 and 25 (a snapshot is the result of that budget: tested in tests/optimize). Every seed at every
budget is judged by `fmlog.check.check`; one JSON line per (problem, initializer, field, budget, seed)
holds the optimizer's estimate, its own margins and the checker's verdict. For a seed the optimizer
calls feasible and the checker does not, the line also says where it fails: the first offending
waypoint (on a waypoint or between two; on a collision-evaluated waypoint, every
`collision_time_stride`-th, or not), the link and obstacle, and the deepest penetration of the
capsules along the checker's dense motion [m]. `--set name=value` overrides an `OptimizeConfig`
field (repeatable), to measure a candidate cause.

`report`: the confusion matrix per field and budget, the false-"feasible" breakdown, success against
budget per family (95 % Wilson intervals) on both fields, the (problem, initializer) pairs solved at
25 and lost at 100, and with `--before` the same problems paired: exact McNemar of every budget.
Not a test; the CPU is shared, so the size is chosen per run (and printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

BUDGETS = (5, 25, 100)


# -- perception and problems ---------------------------------------------------------------------
def perceived(problem, cache: Path | None):
    """(points (N, 4) float32, VoxelSdf) as `fmlog eval` perceives the problem (camera 0, 160x120)."""
    from fmlog.field import VoxelSdf

    path = cache / f"env{problem.env}_seed{problem.seed}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path)
        return z["points"], VoxelSdf(z["origin_m"], float(z["voxel_m"]), z["sdf_m"])
    from fmlog.batch.expert_problem import problem_seed
    from fmlog.plan.plan import PlanConfig, perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.record import NullRecorder
    from fmlog.render import RenderConfig

    cfg = PlanConfig(render=RenderConfig(width=160, height=120, num_cameras=1))
    p = perceive(problem, cfg, NullRecorder(), StageSeeds.derive(problem_seed(problem.env, problem.seed)))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, points=p.points, origin_m=p.sdf.origin_m, voxel_m=p.sdf.voxel_m, sdf_m=p.sdf.sdf_m)
    return p.points, p.sdf


# -- where a false "feasible" fails ----------------------------------------------------------------
def _segment_points(robot, T, cap, n=41):
    """Points (..., n, 3) [m] along a capsule's axis in the base frame. T: (..., 7, 4, 4)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    p = np.asarray(cap.p0_m) + t * (np.asarray(cap.p1_m) - np.asarray(cap.p0_m))  # (n, 3)
    R, o = T[..., cap.link, :3, :3], T[..., cap.link, :3, 3]
    return np.einsum("...ij,nj->...ni", R, p) + o[..., None, :]


def _segment_distance(p0, p1, q0, q1):
    """Distance (...) between segments p0-p1 and q0-q1 (..., 3), clamped closest points."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d2 * r).sum(-1)
    b, c = (d1 * d2).sum(-1), (d1 * r).sum(-1)
    den = np.maximum(a * e - b * b, 1e-18)
    s = np.clip((b * f - c * e) / den, 0.0, 1.0)
    t = np.clip((b * s + f) / np.maximum(e, 1e-18), 0.0, 1.0)
    s = np.clip((b * t - c) / np.maximum(a, 1e-18), 0.0, 1.0)
    return np.linalg.norm(p0 + s[..., None] * d1 - q0 - t[..., None] * d2, axis=-1)


def deepest_penetration(problem, traj_rad: np.ndarray) -> dict:
    """The capsules' deepest penetration [m] (> 0 = inside) along the checker's dense motion, obstacles and self."""
    from fmlog.check import densify
    from fmlog.field import PrimitiveSdf
    from fmlog.robot import load_ur5e

    robot = load_ur5e()
    dense, index = densify(traj_rad, 0.01)
    T = robot.link_poses(dense)  # (M, 7, 4, 4)
    field = PrimitiveSdf(problem.obstacles)
    best = {"obstacle_depth_m": -np.inf, "obstacle_capsule": "", "obstacle_at": -1.0,
            "self_depth_m": -np.inf, "self_pair": "", "self_at": -1.0}
    for cap in robot.capsules:
        if cap.link not in robot.obstacle_links:
            continue
        pts = torch.as_tensor(_segment_points(robot, T, cap))  # (M, n, 3)
        with torch.no_grad():
            d = field.query(pts).amin(-1).numpy() - cap.radius_m  # (M,)
        i = int(np.argmin(d))
        if -d[i] > best["obstacle_depth_m"]:
            best.update(obstacle_depth_m=float(-d[i]), obstacle_capsule=cap.name, obstacle_at=float(index[i]))
    caps = robot.capsules
    for a, ca in enumerate(caps):
        for cb in caps[a + 1:]:
            if (ca.link, cb.link) not in robot.self_collision_pairs and (cb.link, ca.link) not in robot.self_collision_pairs:
                continue
            pa, pb = _segment_points(robot, T, ca, 2), _segment_points(robot, T, cb, 2)
            d = _segment_distance(pa[:, 0], pa[:, 1], pb[:, 0], pb[:, 1]) - ca.radius_m - cb.radius_m
            i = int(np.argmin(d))
            if -d[i] > best["self_depth_m"]:
                best.update(self_depth_m=float(-d[i]), self_pair=f"{ca.name}/{cb.name}", self_at=float(index[i]))
    return best


def failure_location(verdict, stride: int, self_every: int, T: int) -> str:
    """'between waypoints', 'on an evaluated waypoint' or 'on a skipped waypoint' of the cost's sampling."""
    f = verdict.first_bad_index
    if f is None:
        return ""
    if abs(f - round(f)) > 1e-9:
        return "between waypoints"
    i = int(round(f))
    every = stride * (self_every if (verdict.obstacle or "").startswith("self:") else 1)
    return "on an evaluated waypoint" if (i % every == 0 or i == T - 1) else "on a skipped waypoint"


def failure_kind(v) -> str:
    if not v.starts_at_start:
        return "start"
    if not v.collision_free:
        return "self-collision" if (v.obstacle or "").startswith("self:") else "obstacle"
    if not v.within_limits:
        return "limits"
    return "goal" if not v.goal_reached else ""


# -- run -------------------------------------------------------------------------------------------
def run(args) -> int:
    from fmlog.check import check, configs_in_collision
    from fmlog.field import PrimitiveSdf
    from fmlog.optimize import OptimizeConfig, TrajectoryCost, optimize
    from fmlog.batch.expert_problem import problem_seed
    from fmlog.plan.rng import StageSeeds
    from fmlog.robot import load_ur5e
    from fmlog.scene import sample_problem
    from fmlog.seed import SeedCondition, make_initializer

    torch.set_num_threads(args.threads)
    overrides = parse_overrides(args.set, OptimizeConfig)
    cfg = OptimizeConfig(iterations=max(BUDGETS), snapshot_iterations=tuple(b for b in BUDGETS if b < max(BUDGETS)),
                         record_stride=10**6, **overrides)
    inits = {name: make_initializer(name, checkpoint_dir=args.checkpoints) for name in args.inits.split(",")}
    envs = [int(e) for e in args.envs.split(",")]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.exists() and not args.overwrite:
        for line in out.read_text().splitlines():
            r = json.loads(line)
            done.add((r["env"], r["seed"], r["init"]))
    t_all, n_opt, t_opt = time.perf_counter(), 0, 0.0
    with out.open("a" if not args.overwrite else "w") as fh:
        for seed in range(args.first_seed, args.first_seed + args.per_family):
            for env in envs:
                if all((env, seed, i) in done for i in inits):
                    continue
                problem = sample_problem(env, seed, in_collision=configs_in_collision)
                points, voxel = perceived(problem, args.cache)
                stage = StageSeeds.derive(problem_seed(env, seed))
                start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
                goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
                cond = SeedCondition(np.asarray(problem.start_rad), np.asarray(problem.goal_rad), points)
                fields = {k: v for k, v in (("true", PrimitiveSdf(problem.obstacles)), ("perceived", voxel))
                          if k in args.fields.split(",")}
                true_field = PrimitiveSdf(problem.obstacles)
                line = f"env {env} seed {seed}:"
                for name, init in inits.items():
                    if (env, seed, name) in done:
                        continue
                    seeds = init.sample(cond, args.num_seeds, stage.torch("seed")).trajectories_rad.float()
                    for fname, field in fields.items():
                        res = optimize(seeds, start, goal, field, cfg, stage.torch("optimize"))
                        n_opt, t_opt = n_opt + 1, t_opt + res.time_s
                        own = TrajectoryCost(load_ur5e(), true_field, start, goal, cfg, seeds.shape[1],
                                             torch.device("cpu"), torch.float32)
                        marks = ""
                        for b in BUDGETS:
                            if b == cfg.iterations:
                                q, est = res.trajectories_rad, res.feasible
                            else:
                                q, est = res.snapshots[b].trajectories_rad, res.snapshots[b].feasible
                            solved = False
                            for s, traj in enumerate(q.double().numpy()):
                                v = check(problem, traj)
                                solved |= v.feasible
                                row = {"env": env, "seed": seed, "init": name, "field": fname, "budget": b, "s": s,
                                       "own": bool(est[s]), "truth": bool(v.feasible), "kind": failure_kind(v),
                                       "first_bad_index": v.first_bad_index, "link": v.link, "obstacle": v.obstacle,
                                       "reason": v.reason}
                                if bool(est[s]) and not v.feasible:  # the estimate's own margins, on the true field
                                    margins = own.feasibility(q[s:s + 1])
                                    row["own_obs_m"] = float(margins["min_distance_m"][0])
                                    row["own_self_m"] = float(margins["min_self_distance_m"][0])
                                    row["where"] = failure_location(v, cfg.collision_time_stride,
                                                                    cfg.self_collision_every, len(traj))
                                    row.update(deepest_penetration(problem, traj))
                                fh.write(json.dumps(row) + "\n")
                            marks += "x" if solved else "."
                        line += f"  {name}/{fname[0]} {marks}"
                fh.flush()
                print(line, flush=True)
    print(f"optimize: {n_opt} runs of {cfg.iterations} iterations, mean {t_opt / max(n_opt, 1):.3f} s; "
          f"wall {time.perf_counter() - t_all:.0f} s; overrides {overrides}")
    return 0


def parse_overrides(items, OptimizeConfig) -> dict:
    out, fields = {}, {f.name: f for f in dataclasses.fields(OptimizeConfig)}
    for item in items:
        name, _, value = item.partition("=")
        if name not in fields:
            raise SystemExit(f"--set {item}: unknown OptimizeConfig field {name!r}; allowed: {sorted(fields)}")
        default = getattr(OptimizeConfig(), name)
        out[name] = value.lower() in ("1", "true", "yes") if isinstance(default, bool) else type(default)(value)
    return out


# -- report ----------------------------------------------------------------------------------------
def load(path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def wilson(k: int, n: int) -> str:
    from scipy.stats import binomtest

    if n == 0:
        return "   -   "
    ci = binomtest(k, n).proportion_ci(method="wilson")
    return f"{100 * k / n:5.1f} % [{100 * ci.low:4.1f}, {100 * ci.high:5.1f}]"


def solved_table(rows) -> dict:
    """(field, init, env, seed, budget) -> solved (any seed checker-feasible)."""
    out = defaultdict(bool)
    for r in rows:
        out[(r["field"], r["init"], r["env"], r["seed"], r["budget"])] |= r["truth"]
    return out


def mcnemar(a: list[bool], b: list[bool]) -> str:
    from scipy.stats import binomtest

    gain = sum(1 for x, y in zip(a, b) if y and not x)
    loss = sum(1 for x, y in zip(a, b) if x and not y)
    p = binomtest(gain, gain + loss, 0.5).pvalue if gain + loss else 1.0
    return f"+{gain} / -{loss} (exact McNemar p = {p:.3g})"


def report(args) -> int:
    from fmlog.scene.families import FAMILY_NAMES

    rows = load(args.results)
    before = load(args.before) if args.before else None
    envs = sorted({r["env"] for r in rows})
    per_family = len({(r["env"], r["seed"]) for r in rows}) / max(len(envs), 1)
    inits = sorted({r["init"] for r in rows})
    print(f"{args.results}: {len({(r['env'], r['seed']) for r in rows})} problems ({per_family:.0f} per family), "
          f"initializers {inits}, {len(rows)} (seed, budget, field) verdicts")
    for fname in ("true", "perceived"):
        print(f"\n== field: {fname} ==")
        print("confusion of seeds (optimizer's estimate x checker), all initializers pooled:")
        print(f"  {'budget':>6s} {'own+ chk+':>10s} {'own+ chk-':>10s} {'own- chk+':>10s} {'own- chk-':>10s} "
              f"{'precision of feasible':>30s}")
        for b in BUDGETS:
            sel = [r for r in rows if r["field"] == fname and r["budget"] == b]
            c = {(o, t): sum(1 for r in sel if r["own"] == o and r["truth"] == t) for o in (1, 0) for t in (1, 0)}
            print(f"  {b:6d} {c[1, 1]:10d} {c[1, 0]:10d} {c[0, 1]:10d} {c[0, 0]:10d} "
                  f"{wilson(c[1, 1], c[1, 1] + c[1, 0]):>30s}")
        false_pos = [r for r in rows if r["field"] == fname and r["own"] and not r["truth"]]
        if false_pos:
            print(f"false 'feasible' ({len(false_pos)} seed-budgets), by kind / location / link / obstacle:")
            for key in ("kind", "where", "link", "obstacle"):
                cnt = defaultdict(int)
                for r in false_pos:
                    v = r.get(key) or "-"
                    cnt[v if key != "obstacle" else ("self" if v.startswith("self:") else v.split("_")[0])] += 1
                print(f"  {key:9s}: " + ", ".join(f"{k} {v}" for k, v in sorted(cnt.items(), key=lambda kv: -kv[1])))
            obs = np.array([r["obstacle_depth_m"] for r in false_pos if r["kind"] == "obstacle"])
            slf = np.array([r["self_depth_m"] for r in false_pos if r["kind"] == "self-collision"])
            own = np.array([r["own_obs_m"] for r in false_pos if r["kind"] == "obstacle"])
            for label, a in (("obstacle penetration of the capsules [mm]", obs),
                             ("self penetration of the capsules [mm]", slf),
                             ("own sphere margin of those obstacle hits [mm]", own)):
                if len(a):
                    print(f"  {label}: median {1e3 * np.median(a):.1f}, 90th pct {1e3 * np.percentile(a, 90):.1f}, "
                          f"max {1e3 * a.max():.1f}")
            own_self = np.array([r["own_self_m"] for r in false_pos if r["kind"] == "self-collision"])
            if len(own_self):
                print(f"  own self margin of those self hits [mm]: min {1e3 * own_self.min():.1f}, "
                      f"median {1e3 * np.median(own_self):.1f}")
            tol = sum(1 for r in false_pos if r["kind"] == "obstacle" and r["own_obs_m"] < 0)
            print(f"  obstacle hits the estimate let through only by its tolerance (own sphere margin < 0): {tol}")
        solved = solved_table(rows)
        print(f"success against budget per family ({fname} field; 95 % Wilson):")
        for name in inits:
            print(f"  {name}")
            present = {(r["env"], r["seed"]) for r in rows if r["field"] == fname and r["init"] == name}
            for env in envs:
                seeds = sorted({s for e, s in present if e == env})
                line = f"    {FAMILY_NAMES[env]:9s}"
                for b in BUDGETS:
                    k = sum(solved[(fname, name, env, s, b)] for s in seeds)
                    line += f"  @{b:<3d} {wilson(k, len(seeds)):>24s}"
                print(line)
            probs = sorted(present)
            line = f"    {'overall':9s}"
            for b in BUDGETS:
                k = sum(solved[(fname, name, e, s, b)] for e, s in probs)
                line += f"  @{b:<3d} {wilson(k, len(probs)):>24s}"
            print(line)
        keys = sorted({(r["init"], r["env"], r["seed"]) for r in rows if r["field"] == fname})
        lost = [k for k in keys if solved[(fname, *k, 25)] and not solved[(fname, *k, 100)]]
        gained = [k for k in keys if solved[(fname, *k, 100)] and not solved[(fname, *k, 25)]]
        by_env = defaultdict(int)
        for _, e, _ in lost:
            by_env[FAMILY_NAMES[e]] += 1
        print(f"(problem, initializer) pairs solved at 25 and lost at 100: {len(lost)} {dict(by_env)}; "
              f"the other way: {len(gained)}")
        _why_lost(rows, fname, lost)
        if before:
            bsolved = solved_table(before)
            common = [k for k in keys if (fname, *k, 100) in bsolved]
            print(f"paired against --before on the same {len(common)} (problem, initializer) pairs:")
            for b in BUDGETS:
                a_ = [bsolved[(fname, *k, b)] for k in common]
                b_ = [solved[(fname, *k, b)] for k in common]
                print(f"  @{b:<3d} before {100 * np.mean(a_):5.1f} %  after {100 * np.mean(b_):5.1f} %  {mcnemar(a_, b_)}")
    return 0


def _why_lost(rows, fname, lost) -> None:
    """For the seeds checker-feasible at 25 and not at 100 in lost pairs: did the estimate see it?"""
    idx = {(r["init"], r["env"], r["seed"], r["budget"], r["s"]): r for r in rows if r["field"] == fname}
    seen, blind = 0, defaultdict(int)
    for init, env, seed in lost:
        for s in range(100):
            r25, r100 = idx.get((init, env, seed, 25, s)), idx.get((init, env, seed, 100, s))
            if r25 is None or r100 is None:
                break
            if r25["truth"] and not r100["truth"]:
                if r100["own"]:
                    blind[r100["kind"]] += 1
                else:
                    seen += 1
    if lost:
        print(f"  their seeds feasible at 25, not at 100: the estimate says infeasible at 100 for {seen} "
              f"(keeping the best iterate saves them); says feasible for {sum(blind.values())} {dict(blind)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--per-family", type=int, default=12)
    r.add_argument("--first-seed", type=int, default=60000)
    r.add_argument("--envs", default="1,2,3,4,5,6,7")
    r.add_argument("--inits", default="linear-batch,transformer-batch,fm-2")
    r.add_argument("--fields", default="true,perceived", help="true, perceived or both")
    r.add_argument("--num-seeds", type=int, default=10)
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--cache", type=Path, default=None, help="folder caching the perceived cloud and field (.npz)")
    r.add_argument("--checkpoints", default=None)
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    r.add_argument("--out", required=True)
    r.add_argument("--overwrite", action="store_true", help="start the file afresh (default: resume)")
    p = sub.add_parser("report")
    p.add_argument("results")
    p.add_argument("--before", default=None)
    args = ap.parse_args(argv)
    return run(args) if args.cmd == "run" else report(args)


if __name__ == "__main__":
    raise SystemExit(main())
