"""fm-K-selN against its cost (issue 23, item 4): success of N = 20 / 50 / 100 drawn seeds beside plain fm-2.

For fresh problems of every family (`sample_problem(env, seed)`, seeds from `--first-seed`, never in a
preset), each problem is perceived once as `fmlog eval` does (camera 0 at 160 x 120, one view,
segmented, reconstructed; the same stage seeds), then every initializer of `--inits` seeds and
optimizes on that one perceived field (`fmlog.plan.plan.seed_and_optimize`, the evaluation's own
call) and every seed is judged by the ground-truth checker at each budget. Printed:
- success per initializer and budget with its Wilson 95 % interval, and the exact McNemar test of
  each initializer against the first one (`--inits`' first, fm-2 by default) on the same problems;
- the seeding time per plan (for fm-K-selN the N draws plus the scoring that picks the best 10),
  median and 90th percentile, measured inside the same runs, and its ratio to the first initializer's.

The timings are only comparable side by side within one run (`--threads 1` on an idle machine for
the figures of the issue); the success rates do not depend on the load.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_selection.py [--per-family 20] [--first-seed 70000] \
        [--inits fm-2,fm-2-sel20,fm-2-sel50,fm-2-sel100] [--budgets 0,5,25] [--checkpoints ROOT] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def plan_problem(problem, inits: list[str], initializers: dict, budgets: tuple[int, ...], checkpoints):
    """{init: {"solved": {budget: bool}, "seed_s": float}} for one problem, perceived once."""
    from fmlog.batch.eval import EvalConfig
    from fmlog.batch.expert_problem import problem_seed
    from fmlog.errors import ProblemError
    from fmlog.plan.plan import perceive, seed_and_optimize
    from fmlog.plan.pose_goal import plan_goals
    from fmlog.plan.rng import StageSeeds
    from fmlog.record import NullRecorder

    config = EvalConfig(inits=tuple(inits), budgets=budgets, checkpoint_dir=checkpoints)
    rec = NullRecorder()
    seeds = StageSeeds.derive(problem_seed(problem.env, problem.seed))
    try:
        goals = plan_goals(problem, config.plan_config(inits[0]), rec, seeds)
    except ProblemError:  # a pose goal with no free IK solution: every initializer fails it
        return {name: {"solved": {b: False for b in budgets}, "seed_s": float("nan")} for name in inits}
    perception = perceive(problem, config.plan_config(inits[0]), rec, seeds)
    out = {}
    for name in inits:
        res = seed_and_optimize(problem, perception, config.plan_config(name), rec, seeds,
                                initializer=initializers[name], budgets=budgets, goals=goals)
        out[name] = {"solved": {b: bool(res.by_budget[b].success) for b in budgets}, "seed_s": float(res.times_s["seed"])}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-family", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=70000)
    ap.add_argument("--envs", default="1,2,3,4,5,6,7")
    ap.add_argument("--inits", default="fm-2,fm-2-sel20,fm-2-sel50,fm-2-sel100")
    ap.add_argument("--budgets", default="0,5,25")
    ap.add_argument("--checkpoints", default=None, help="checkpoint root (default: the shipped ones)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None, help="write the per-problem outcomes here")
    args = ap.parse_args(argv)

    import torch

    from fmlog.analyze.stats import mcnemar_exact, wilson_interval
    from fmlog.check import configs_in_collision
    from fmlog.scene.sampler import sample_problem
    from fmlog.seed import make_initializer

    torch.set_num_threads(args.threads)
    inits = args.inits.split(",")
    budgets = tuple(int(b) for b in args.budgets.split(","))
    initializers = {name: make_initializer(name, checkpoint_dir=args.checkpoints) for name in inits}
    rows = []
    t_all = time.perf_counter()
    for k in range(args.per_family):
        for env in (int(e) for e in args.envs.split(",")):
            problem = sample_problem(env, args.first_seed + k, in_collision=configs_in_collision)
            res = plan_problem(problem, inits, initializers, budgets, args.checkpoints)
            rows.append({"env": env, "seed": args.first_seed + k, **res})
            print(f"env {env} seed {args.first_seed + k}: " + "  ".join(
                f"{n} " + "".join("x" if r["solved"][b] else "." for b in budgets) + f" {r['seed_s'] * 1e3:.0f}ms"
                for n, r in res.items()), flush=True)
    n = len(rows)
    print(f"\n{n} fresh problems ({args.per_family} per family, seeds {args.first_seed}+), budgets {budgets}, "
          f"torch threads {args.threads}, wall {time.perf_counter() - t_all:.0f} s")
    first = inits[0]
    print(f"{'initializer':14s}" + "".join(f" {'@' + str(b):>22s}" for b in budgets) + "   seed ms (median / p90, ratio)")
    base_t = np.nanmedian([r[first]["seed_s"] for r in rows])
    for name in inits:
        cells = []
        for b in budgets:
            ok = np.array([r[name]["solved"][b] for r in rows])
            lo, hi = wilson_interval(int(ok.sum()), n)
            cell = f"{100 * ok.mean():5.1f} [{100 * lo:4.1f}-{100 * hi:4.1f}]"
            if name != first:
                ref = np.array([r[first]["solved"][b] for r in rows])
                cell += f" p={mcnemar_exact(int((ref & ~ok).sum()), int((ok & ~ref).sum())):.2g}"
            cells.append(f" {cell:>22s}")
        t = np.array([r[name]["seed_s"] for r in rows])
        print(f"{name:14s}" + "".join(cells) + f"   {np.nanmedian(t) * 1e3:6.1f} / {np.nanpercentile(t, 90) * 1e3:6.1f}"
              f" ({np.nanmedian(t) / base_t:.2f}x)")
    print(f"p: exact McNemar against {first} on the same problems (its discordant pairs only)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "rows": [{**r, **{k: {"solved": {str(b): v for b, v in r[k]["solved"].items()},
                                                               "seed_s": r[k]["seed_s"]} for k in inits}}
                                                    for r in rows]}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
