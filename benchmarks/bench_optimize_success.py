"""Ground-truth success of `linear` vs `linear-batch` on the scene suite (prints a table; not a test).

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_optimize_success.py --field primitive
    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_optimize_success.py --field voxel --cache recordings/bench_fields

For `--per-family` problems of every family (`sample_problem(env, seed)`, seeds from `--first-seed`,
off the training seeds), the collision field is either the true primitives (`PrimitiveSdf`, fast,
for tuning) or the single-view reconstruction the planner uses (`perceive` at 160x120, camera 0).
`linear` (1 seed) and `linear-batch` (`--seeds` identical seeds) are optimized for `--iterations`
with snapshots at 5 and 25 and every seed is judged by `fmlog.check.check`. A problem is solved at
budget b when at least one seed is feasible. Also printed: optimize time at each budget (snapshot
`elapsed_s`), the time of one cost + gradient evaluation of 10 seeds on each problem's field, and
how the optimizer's own feasibility estimate agrees with the checker.
`--set name=value` overrides an `OptimizeConfig` field (repeatable) for tuning.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from fmlog.check import configs_in_collision
from fmlog.check import check
from fmlog.field import PrimitiveSdf, VoxelSdf
from fmlog.optimize import OptimizeConfig, TrajectoryCost, optimize
from fmlog.robot import load_ur5e
from fmlog.scene import sample_problem
from fmlog.scene.families import FAMILY_NAMES
from fmlog.seed import SeedCondition, make_initializer

BUDGETS = (0, 5, 25, 100)


def cost_grad_time_s(problem, field, cfg: OptimizeConfig, seeds: torch.Tensor, repeats: int = 10) -> float:
    """Median wall time of one cost + gradient evaluation of these seeds (S, 128, 6) on this problem's field."""
    start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
    goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
    cost = TrajectoryCost(load_ur5e(), field, start, goal, cfg, seeds.shape[1], torch.device("cpu"), torch.float32)
    cost.evaluate(seeds, with_grad=True)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        cost.evaluate(seeds, with_grad=True)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def voxel_field(problem, cache: Path | None) -> VoxelSdf:
    """The planner's perceived field (one camera, 160x120), cached as .npz when `cache` is given."""
    path = cache / f"env{problem.env}_seed{problem.seed}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path)
        return VoxelSdf(z["origin_m"], float(z["voxel_m"]), z["sdf_m"])
    from fmlog.plan.plan import PlanConfig, perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.record import NullRecorder
    from fmlog.render import RenderConfig

    cfg = PlanConfig(render=RenderConfig(width=160, height=120, num_cameras=1))
    sdf = perceive(problem, cfg, NullRecorder(), StageSeeds.derive(0)).sdf
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, origin_m=sdf.origin_m, voxel_m=sdf.voxel_m, sdf_m=sdf.sdf_m)
    return sdf


def parse_overrides(items: list[str]) -> dict:
    out = {}
    fields = {f.name: f for f in dataclasses.fields(OptimizeConfig)}
    for item in items:
        name, _, value = item.partition("=")
        if name not in fields:
            raise SystemExit(f"--set {item}: unknown OptimizeConfig field {name!r}; allowed: {sorted(fields)}")
        default = getattr(OptimizeConfig(), name)
        out[name] = type(default)(value) if not isinstance(default, bool) else value.lower() in ("1", "true", "yes")
    return out


def seeds_for(problem, init_name: str, num_seeds: int) -> torch.Tensor:
    cond = SeedCondition(np.asarray(problem.start_rad), np.asarray(problem.goal_rad), np.zeros((1, 4), np.float32))
    return make_initializer(init_name).sample(cond, num_seeds, torch.Generator().manual_seed(0)).trajectories_rad


def run_one(problem, field, init_name: str, num_seeds: int, cfg: OptimizeConfig):
    """-> {budget: (solved, optimizer_says_feasible (S,), checker_feasible (S,), elapsed_s)}."""
    seeds = seeds_for(problem, init_name, num_seeds)
    start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
    goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
    res = optimize(seeds, start, goal, field, cfg, torch.Generator().manual_seed(0))
    out = {}
    for b in BUDGETS:
        if b == cfg.iterations:
            q, own, t = res.trajectories_rad, res.feasible, res.time_s
        elif b == 0:
            q, own, t = seeds, None, 0.0
        else:
            s = res.snapshots[b]
            q, own, t = s.trajectories_rad, s.feasible, s.elapsed_s
        truth = np.array([check(problem, traj.double().numpy()).feasible for traj in q])
        own = np.zeros(len(q), bool) if own is None else own.numpy()
        out[b] = (bool(truth.any()), own, truth, t)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field", choices=("primitive", "voxel"), default="primitive")
    ap.add_argument("--per-family", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--envs", type=str, default="1,2,3,4,5,6,7")
    ap.add_argument("--seeds", type=int, default=10, help="linear-batch seed count")
    ap.add_argument("--cache", type=Path, default=None, help="folder caching perceived fields (.npz)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--inits", type=str, default="linear,linear-batch")
    ap.add_argument("--threads", type=int, default=2, help="torch threads (1 is faster on a loaded machine)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    cfg = OptimizeConfig(iterations=max(BUDGETS), snapshot_iterations=tuple(b for b in BUDGETS if 0 < b < max(BUDGETS)),
                         **parse_overrides(args.set))
    envs = [int(e) for e in args.envs.split(",")]
    inits = args.inits.split(",")
    solved = {(i, e, b): 0 for i in inits for e in envs for b in BUDGETS}
    times = {(i, b): [] for i in inits for b in BUDGETS}
    agree = {i: np.zeros((2, 2), int) for i in inits}  # [own, truth] at the final budget
    cost_grad = []  # per problem: one cost + gradient of `--seeds` linear seeds [s]
    t_all = time.perf_counter()
    for env in envs:
        for seed in range(args.first_seed, args.first_seed + args.per_family):
            problem = sample_problem(env, seed, in_collision=configs_in_collision)
            field = PrimitiveSdf(problem.obstacles) if args.field == "primitive" else voxel_field(problem, args.cache)
            line = f"env {env} seed {seed}:"
            cost_grad.append(cost_grad_time_s(problem, field, cfg, seeds_for(problem, "linear-batch", args.seeds)))
            for init in inits:
                out = run_one(problem, field, init, 1 if init == "linear" else args.seeds, cfg)
                for b, (ok, own, truth, t) in out.items():
                    solved[(init, env, b)] += ok
                    times[(init, b)].append(t)
                own, truth = out[max(BUDGETS)][1], out[max(BUDGETS)][2]
                for o, tr in zip(own, truth):
                    agree[init][int(o), int(tr)] += 1
                line += f"  {init} " + "".join("x" if out[b][0] else "." for b in BUDGETS)
            print(line, flush=True)
    n = args.per_family
    print(f"\nfield={args.field} problems/family={n} seeds(batch)={args.seeds} overrides={args.set} "
          f"wall {time.perf_counter() - t_all:.0f} s")
    header = f"{'family':10s}" + "".join(f" {i[:12]:>12s}@{b:<3d}" for i in inits for b in BUDGETS)
    print(header)
    for env in envs:
        print(f"{FAMILY_NAMES[env]:10s}" + "".join(f" {100 * solved[(i, env, b)] / n:15.0f}%"[:17]
                                                    for i in inits for b in BUDGETS))
    tot = n * len(envs)
    print(f"{'overall':10s}" + "".join(f" {100 * sum(solved[(i, e, b)] for e in envs) / tot:15.1f}%"[:17]
                                          for i in inits for b in BUDGETS))
    print(f"{'median s':10s}" + "".join(f" {np.median(times[(i, b)]):16.3f}" for i in inits for b in BUDGETS))
    print(f"one cost + gradient, {args.seeds} seeds x 128 x 6, over the {len(cost_grad)} problems: median "
          f"{np.median(cost_grad) * 1e3:.2f} ms, 90th percentile {np.percentile(cost_grad, 90) * 1e3:.2f} ms")
    for i in inits:
        a = agree[i]
        print(f"{i}: optimizer-feasible vs checker-feasible at {max(BUDGETS)} (seeds): "
              f"both {a[1, 1]}, own-only {a[1, 0]}, checker-only {a[0, 1]}, neither {a[0, 0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
