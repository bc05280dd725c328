"""Planning time (seed + optimize) of FM-1 + 25 iterations beside Linear-batch + 25, on this CPU.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_planning_time.py [--per-family 15] [--threads 2]
        [--cache recordings/bench_perception]
    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_planning_time.py --data recordings/<dataset> [--problems 140]

For `--per-family` problems of every family (`sample_problem(env, seed)` from `--first-seed`, off the
training seeds: 15 x 7 = 105 by default), the planner's perception runs once (one camera at 160x120:
the labelled cloud FM-1 is conditioned on and the reconstructed field), cached as .npz with `--cache`.
With `--data`, the problems of a dataset folder are used instead, each with its recorded camera-0
cloud and the true obstacles baked into the planner's voxel grid (`ReconstructConfig`'s 3 cm grid):
no rendering, so 100+ problems are cheap; the field is the same `VoxelSdf` type at the same size.
Then each initializer samples 10 seeds and the optimizer runs 25 iterations with the planner's
bookkeeping (history every iteration), and without it ("bare"). Printed: medians over the problems of
seed time, optimize time and their sum (the paper's planning time; its GPU figure for FM-1 is 114 ms),
the initializers alternated per problem so both see the same machine load. Not a test.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_planning_time.py --baseline-tree /tmp/base ...

With `--baseline-tree DIR` (a checkout of the code to compare with, e.g. `git archive REV fmlog | tar -x -C DIR`),
the same measurement runs side by side in a second process that imports DIR's fmlog; per problem the
two processes take turns (order alternated), so both see the same load, and the ratio of the medians
(this tree / baseline) is printed per column.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_planning_time.py --compile [--baseline-tree DIR] ...

With `--compile` this tree's optimizer runs its cost through torch.compile (`OptimizeConfig.compile`;
the baseline process stays as its tree has it). The warm-up (compiling every variant: one untimed plan
per initializer on the first problem, then one of 7 seeds, which makes the seed axis dynamic) is timed
and printed apart; the medians are of the compiled code only.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from fmlog.check import configs_in_collision
from fmlog.field import VoxelSdf
from fmlog.optimize import optimize
from fmlog.plan.plan import PlanConfig
from fmlog.scene import sample_problem
from fmlog.seed import SeedCondition, make_initializer


def perception(problem, cache: Path | None):
    """(points (N, 4) float32, VoxelSdf) of the planner's one-camera perception, cached when asked."""
    path = cache / f"env{problem.env}_seed{problem.seed}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path)
        return z["points"], VoxelSdf(z["origin_m"], float(z["voxel_m"]), z["sdf_m"])
    from fmlog.plan.plan import perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.record import NullRecorder
    from fmlog.render import RenderConfig

    cfg = PlanConfig(render=RenderConfig(width=160, height=120, num_cameras=1))
    p = perceive(problem, cfg, NullRecorder(), StageSeeds.derive(0))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, points=p.points, origin_m=p.sdf.origin_m, voxel_m=p.sdf.voxel_m, sdf_m=p.sdf.sdf_m)
    return p.points, p.sdf


def dataset_problems(folder: Path, limit: int):
    """[(problem, points (N, 4), VoxelSdf)] of `limit` problems of a dataset folder, evenly spaced."""
    from fmlog.field import from_primitives_grid
    from fmlog.batch.dataset import load_dataset
    from fmlog.reconstruct import ReconstructConfig
    from fmlog.scene import problem_from_dict

    ds = load_dataset(folder)
    rc = ReconstructConfig()
    out = []
    for i in np.linspace(0, len(ds) - 1, min(limit, len(ds))).round().astype(int):  # spread over the envs
        problem = problem_from_dict(ds.problems[i], where=str(ds.problem_id[i]), in_collision=configs_in_collision)
        out.append((problem, ds.clouds[i, 0], from_primitives_grid(problem.obstacles, rc.origin_m, rc.voxel_m, rc.shape)))
    return out


def sampled_problems(per_family: int, first_seed: int, cache: Path | None):
    for seed in range(first_seed, first_seed + per_family):
        for env in range(1, 8):
            problem = sample_problem(env, seed, in_collision=configs_in_collision)
            yield (problem, *perception(problem, cache))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-family", type=int, default=15)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=25)
    ap.add_argument("--inits", default="fm-1,linear-batch")
    ap.add_argument("--cache", type=Path, default=None, help="folder caching the perceived cloud and field (.npz)")
    ap.add_argument("--checkpoints", default=None)
    ap.add_argument("--data", type=Path, default=None, help="dataset folder: its problems and recorded clouds")
    ap.add_argument("--problems", type=int, default=140, help="with --data: at most this many problems")
    ap.add_argument("--baseline-tree", default=None, help="a tree whose fmlog is timed side by side (child process)")
    ap.add_argument("--compile", action="store_true", help="this tree's optimizer through torch.compile "
                    "(warm-up printed apart; not passed to the baseline)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    inits = args.inits.split(",")
    plan = PlanConfig(iterations=args.iters)
    base = plan.optimizer_config(())
    if args.compile and not args.worker:
        base = dataclasses.replace(base, compile=True)
    cfg = {"planner": base, "bare": dataclasses.replace(base, record_stride=10**6)}
    made = {name: make_initializer(name, checkpoint_dir=args.checkpoints) for name in inits}
    if args.worker:
        return worker_loop(args, inits, made, plan, cfg)
    times = {(i, k): [] for i in inits for k in ("seed", "planner", "bare")}
    cpu = {(i, k): [] for i in inits for k in ("seed", "planner", "bare")}  # process CPU time of the same calls
    n = 0
    problems = (dataset_problems(args.data, args.problems) if args.data
                else sampled_problems(args.per_family, args.first_seed, args.cache))
    base_times = {k: [] for k in times}
    worker = _Baseline(args, argv) if args.baseline_tree else None
    if args.compile:
        problems = iter(problems)
        first = next(problems)
        t0 = time.perf_counter()
        warm_up(first, inits, made, plan, cfg)
        print(f"compile warm-up: {time.perf_counter() - t0:.1f} s (untimed; inductor's on-disk cache makes a later "
              f"process faster)", flush=True)
        problems = (p for seq in ((first,), problems) for p in seq)

    def measure_here(problem, points, field, n):
        out = measure(problem, points, field, n, inits, made, plan, cfg)
        for k, (w, c) in out.items():
            times[k].append(w)
            cpu[k].append(c)

    for problem, points, field in problems:
        if worker is None:
            measure_here(problem, points, field, n)
        else:
            order = (True, False) if n % 2 == 0 else (False, True)
            for here in order:
                if here:
                    measure_here(problem, points, field, n)
                else:
                    for k, (w, _) in worker.measure(n).items():
                        base_times[tuple(k.split("|"))].append(w)
        n += 1
        if n % 20 == 0:
            print(f"... {n} problems", flush=True)
    where = f"from {args.data}" if args.data else f"{args.per_family} per family"
    print(f"{n} problems ({where}), {args.iters} iterations, 10 seeds, "
          f"{torch.get_num_threads()} torch threads; medians [ms]")
    for label, table in (("wall", times), ("process CPU (all threads)", cpu)):
        print(f"{label}: {'initializer':14s} {'seed':>7s} {'optimize':>9s} {'seed+opt':>9s} {'opt bare':>9s} {'seed+bare':>9s}")
        for name in inits:
            s = np.array(table[(name, "seed")])
            o, b = np.array(table[(name, "planner")]), np.array(table[(name, "bare")])
            print(f"{' ' * len(label)}  {name:14s} {1e3 * np.median(s):7.1f} {1e3 * np.median(o):9.1f} "
                  f"{1e3 * np.median(s + o):9.1f} {1e3 * np.median(b):9.1f} {1e3 * np.median(s + b):9.1f}")
    if worker is not None:
        print(f"side by side with {args.baseline_tree} (wall medians [ms], this tree / baseline):")
        for name in inits:
            for label, parts in (("seed", ("seed",)), ("optimize", ("planner",)), ("seed+opt", ("seed", "planner")),
                                 ("opt bare", ("bare",)), ("seed+bare", ("seed", "bare"))):
                a = np.median(sum(np.array(times[(name, p)]) for p in parts))
                b = np.median(sum(np.array(base_times[(name, p)]) for p in parts))
                print(f"  {name:14s} {label:9s} {1e3 * a:8.1f} vs {1e3 * b:8.1f}  ratio {a / b:.2f}")
        worker.close()
    print(f"targets: fm-1 + {args.iters} <= 60 ms, linear-batch + {args.iters} <= 55 ms median (seed+opt); "
          f"<= 0.5x today's code side by side")
    return 0


def warm_up(item, inits, made, plan, cfg) -> None:
    """Compile every variant the timed plans use: a plan per initializer and kind, then with 7 seeds."""
    problem, points, field = item
    start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
    goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
    cond = SeedCondition(start.numpy(), goal.numpy(), points)
    for num_seeds in (plan.num_seeds, 7):
        for name in inits:
            seeds = made[name].sample(cond, num_seeds, torch.Generator().manual_seed(0)).trajectories_rad.float()
            for kind in ("planner", "bare"):
                optimize(seeds, start, goal, field, cfg[kind], torch.Generator().manual_seed(0))


def measure(problem, points, field, n, inits, made, plan, cfg) -> dict:
    """{(init, part): (wall s, process CPU s)} of one problem: seed, then the planner's and the bare optimize."""
    start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
    goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
    cond = SeedCondition(start.numpy(), goal.numpy(), points)
    out = {}
    for name in (inits if n % 2 == 0 else inits[::-1]):
        c0 = time.process_time()
        sr = made[name].sample(cond, plan.num_seeds, torch.Generator().manual_seed(n))
        out[(name, "seed")] = (sr.time_s, time.process_time() - c0)
        for kind in (("planner", "bare") if n % 2 == 0 else ("bare", "planner")):
            c0 = time.process_time()
            res = optimize(sr.trajectories_rad.float(), start, goal, field, cfg[kind], torch.Generator().manual_seed(n))
            out[(name, kind)] = (res.time_s, time.process_time() - c0)
    return out


class _Baseline:
    """The same benchmark in a child process importing another tree's fmlog, one problem per request."""

    def __init__(self, args, argv):
        import os
        import subprocess
        import sys

        env = dict(os.environ, PYTHONPATH=str(Path(args.baseline_tree).resolve()))
        cmd = [sys.executable, str(Path(__file__).resolve()), *[a for a in (argv or sys.argv[1:])], "--worker"]
        i = cmd.index("--baseline-tree")
        del cmd[i:i + 2]
        cmd = [a for a in cmd if a != "--compile"]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)

    def measure(self, n: int) -> dict:
        import json

        self.proc.stdin.write(f"{n}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def worker_loop(args, inits, made, plan, cfg) -> int:
    """--worker: read problem numbers on stdin, answer {"init|part": [wall, cpu]} lines on stdout."""
    import json
    import sys

    problems = list(dataset_problems(args.data, args.problems) if args.data
                    else sampled_problems(args.per_family, args.first_seed, args.cache))
    for line in sys.stdin:
        n = int(line)
        problem, points, field = problems[n]
        out = measure(problem, points, field, n, inits, made, plan, cfg)
        print(json.dumps({f"{k[0]}|{k[1]}": v for k, v in out.items()}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
