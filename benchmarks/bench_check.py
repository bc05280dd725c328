"""The ground-truth checker's time on the trajectories an evaluation checks, beside another tree's checker.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_check.py [--per-family 3] [--first-seed 61000]
        [--cache recordings/bench_perception] [--trajectories recordings/bench_check/trajectories.npz]
        [--baseline-tree DIR] [--rounds 3]

The trajectories are what `fmlog eval` checks for a problem: the seeds (budget 0) and the optimized
trajectories at 5 / 25 / 100 iterations of fm-2 and linear-batch, 10 seeds each, planned on the
one-camera perceived field of `--per-family` problems of every family (the planning benchmark's
perception cache). They are made once and kept in `--trajectories` (re-made when it is absent).

Each round times `check` on every trajectory (after one untimed pass that builds the collision
worlds) here and, with `--baseline-tree DIR` (e.g. `git archive REV fmlog | tar -x -C DIR`), in a
child process importing DIR's fmlog, the order alternated per round. Printed: mean and median ms per
check and the ratio of the totals; whether every verdict (all fields but `time_s` and `num_fcl_calls`)
is the same in both trees, and the fcl calls of each (a tighter broad phase calls fcl less for the
same verdict). Not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BUDGETS = (0, 5, 25, 100)
INITS = ("fm-2", "linear-batch")


def make_trajectories(path: Path, per_family: int, first_seed: int, cache: Path | None) -> None:
    """Plan the problems and save (problem json, trajectory) pairs to `path` (.npz)."""
    import torch

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_planning_time import sampled_problems

    from fmlog.optimize import optimize
    from fmlog.plan.plan import PlanConfig
    from fmlog.scene import problem_to_dict
    from fmlog.seed import SeedCondition, make_initializer

    torch.set_num_threads(1)
    plan = PlanConfig(iterations=max(BUDGETS))
    cfg = plan.optimizer_config(tuple(b for b in BUDGETS if 0 < b < max(BUDGETS)))
    made = {name: make_initializer(name) for name in INITS}
    problems, which, trajs = [], [], []
    for n, (problem, points, field) in enumerate(sampled_problems(per_family, first_seed, cache)):
        problems.append(json.dumps(problem_to_dict(problem)))
        start = torch.as_tensor(np.asarray(problem.start_rad), dtype=torch.float32)
        goal = torch.as_tensor(np.asarray(problem.goal_rad), dtype=torch.float32)
        cond = SeedCondition(start.numpy(), goal.numpy(), points)
        for name in INITS:
            seeds = made[name].sample(cond, plan.num_seeds, torch.Generator().manual_seed(n)).trajectories_rad.float()
            res = optimize(seeds, start, goal, field, cfg, torch.Generator().manual_seed(n))
            per_budget = {0: seeds, max(BUDGETS): res.trajectories_rad}
            per_budget.update({b: s.trajectories_rad for b, s in res.snapshots.items()})
            for b in BUDGETS:
                for q in per_budget[b]:
                    which.append(n)
                    trajs.append(q.double().numpy())
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, problems=np.array(problems), problem_index=np.array(which), trajectories_rad=np.stack(trajs))


def load(path: Path):
    from fmlog.check import configs_in_collision
    from fmlog.scene import problem_from_dict

    z = np.load(path)
    problems = [problem_from_dict(json.loads(s), where=f"{path} problem {i}", in_collision=configs_in_collision)
                for i, s in enumerate(z["problems"])]
    return [(problems[i], q) for i, q in zip(z["problem_index"], z["trajectories_rad"])]


def time_checks(items) -> tuple[list[float], list[dict]]:
    """Seconds per check and the verdicts (as dicts, time_s dropped) of every (problem, trajectory)."""
    import torch  # noqa: F401 - as in `fmlog eval` (numpy's checker runs ~1.5x faster with torch loaded, both trees)

    from fmlog.check import check

    for p, q in items[:: max(1, len(items) // 50)]:
        check(p, q)  # builds every scene's collision world before the timed pass
    seconds, verdicts = [], []
    for p, q in items:
        t0 = time.perf_counter()
        v = check(p, q)
        seconds.append(time.perf_counter() - t0)
        d = dataclasses.asdict(v)
        d.pop("time_s")
        verdicts.append(d)  # num_fcl_calls kept apart: a tighter broad phase calls fcl less, same verdict
    return seconds, verdicts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-family", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=61000)
    ap.add_argument("--cache", type=Path, default=Path("recordings/bench_perception"))
    ap.add_argument("--trajectories", type=Path, default=Path("recordings/bench_check/trajectories.npz"))
    ap.add_argument("--baseline-tree", default=None)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if not args.trajectories.exists():
        t0 = time.perf_counter()
        make_trajectories(args.trajectories, args.per_family, args.first_seed, args.cache)
        print(f"made {args.trajectories} in {time.perf_counter() - t0:.0f} s", flush=True)
    items = load(args.trajectories)
    if args.worker:
        s, v = time_checks(items)
        print(json.dumps({"seconds": s, "verdicts": v}), flush=True)
        return 0
    here, there, same = [], [], None
    for r in range(args.rounds):
        for this in ((True, False) if r % 2 == 0 else (False, True)):
            if this:
                s, v_here = time_checks(items)
                here.append(s)
            elif args.baseline_tree:
                env = dict(os.environ, PYTHONPATH=str(Path(args.baseline_tree).resolve()))
                cmd = [sys.executable, str(Path(__file__).resolve()), "--trajectories", str(args.trajectories), "--worker"]
                out = json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout)
                there.append(out["seconds"])
                same = out["verdicts"]
    n = len(items)
    print(f"{n} trajectories of {len({id(p) for p, _ in items})} problems ({', '.join(INITS)} at budgets "
          f"{BUDGETS}), {args.rounds} rounds")
    for label, runs in (("this tree", here), (f"baseline {args.baseline_tree}", there)):
        if runs:
            a = np.array(runs) * 1e3
            print(f"  {label}: mean {a.mean():.2f} ms, median {np.median(a):.2f} ms per check; "
                  f"per round total {', '.join(f'{t:.2f}' for t in a.sum(1) / 1e3)} s")
    if there:
        ratios = np.array(here).sum(1) / np.array(there).sum(1)
        print(f"  ratio of totals (this / baseline) per round: {', '.join(f'{x:.2f}' for x in ratios)}")
        calls = [sum(v["num_fcl_calls"] for v in vs) for vs in (v_here, same)]
        strip = lambda v: {k: x for k, x in v.items() if k != "num_fcl_calls"}  # noqa: E731
        diff = [i for i, (a, b) in enumerate(zip(v_here, same)) if strip(a) != strip(b)]
        print(f"  verdicts identical in both trees (every field but time_s and num_fcl_calls): {not diff} "
              f"({len(diff)} of {n} differ{': first ' + str(diff[:5]) if diff else ''})")
        print(f"  fcl calls: {calls[0]} here, {calls[1]} in the baseline ({calls[0] / max(1, calls[1]):.2f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
