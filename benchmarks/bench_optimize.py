"""Benchmark of fmlog.optimize on this CPU (prints figures; not a test).

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_optimize.py [--threads 2] [--device cpu|cuda]

10 seeds x 128 waypoints x 6 joints, a box on the straight line between start and goal:
1. one cost + gradient evaluation (`TrajectoryCost.evaluate(q, with_grad=True)`; also through
   autograd via `total(q).backward()`, and the optimizer's own call on the free control points),
   PrimitiveSdf and VoxelSdf 64^3, with the default settings and with "dense" collision sampling
   (every 2nd waypoint, self-collision at each of them: the defaults before the speed work);
2. optimize() wall time at 5 / 25 / 100 iterations, median of --repeats runs, with no bookkeeping and with the planner's (history every iteration, snapshots at 5 and 25), runs
   alternated, and the bookkeeping's share (target <= +10 % at 25 iterations);
3. batched L-BFGS (per-seed adaptive line search) vs torch.optim.LBFGS (one strong-Wolfe search for
   all), from 10 differently bent seeds, no particle phase;
4. (`--only kernels`) the hand-written kernels against the plain torch forms they replace, same inputs,
   alternated: `along_time(M, q)` vs `M @ q` (the cost's difference matrix), `LinkPoints.in_base` vs a
   (3, 3) x (3,) product per point (the feasibility estimate's sphere centres at 1,280 configurations),
   and the FK chain as batched matmuls vs the broadcast form `torch.compile` gets.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

import torch

from fmlog.field import PrimitiveSdf, from_primitives_grid
from fmlog.optimize import OptimizeConfig, TrajectoryCost, optimize
from fmlog.optimize.optimize import _Problem
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
GOAL = torch.tensor([2.0, -1.2, 1.4, -1.77, -1.57, 0.0])
OBSTACLES = [Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table"),
             Obstacle("box", (0.2, 0.2, 0.4), (-0.25, -0.62, 0.2), name="block")]
DENSE = dict(collision_time_stride=2, self_collision_every=1, particle_time_stride=4)


def seeds(S=10, T=128, device="cpu"):
    return (START + (GOAL - START) * torch.linspace(0, 1, T)[:, None]).expand(S, T, 6).clone().to(device)


def sync(device):
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize()


def timeit(fn, device, n=50):
    for _ in range(5):
        fn()
    sync(device)
    t = time.perf_counter()
    for _ in range(n):
        fn()
    sync(device)
    return (time.perf_counter() - t) / n


def fields():
    return (("PrimitiveSdf", PrimitiveSdf(OBSTACLES)),
            ("VoxelSdf 64^3", from_primitives_grid(OBSTACLES, (-1.0, -1.0, -0.2), 2.0 / 64, (64, 64, 64))))


def bench_cost(device):
    dev = torch.device(device)
    q0 = seeds(device=device) + 0.01 * torch.randn(10, 128, 6, generator=torch.Generator().manual_seed(0)).to(device)
    for (name, field), (label, kw) in itertools.product(fields(), (("default", {}), ("dense", DENSE))):
        cfg = OptimizeConfig(device=device, **kw)
        cost = TrajectoryCost(load_ur5e(), field, START, GOAL, cfg, 128, dev, torch.float32)
        prob = _Problem(cost, cfg, 128)
        x0, idx = prob.from_q(q0).reshape(10, -1), torch.arange(10, device=dev)

        def autograd():
            q = q0.clone().requires_grad_(True)
            cost.total(q)[0].sum().backward()

        t_eval = timeit(lambda: cost.evaluate(q0, with_grad=True), device)
        t_opt = timeit(lambda: prob.value_and_grad(x0, idx), device)
        t_auto = timeit(autograd, device)
        t_cost = timeit(lambda: cost.evaluate(q0), device)
        print(f"cost+grad {name:13s} {label:7s}: {t_eval * 1e3:6.2f} ms   on control points {t_opt * 1e3:6.2f} ms   "
              f"via autograd {t_auto * 1e3:6.2f} ms   cost only {t_cost * 1e3:6.2f} ms")


def bench_iterations(device, repeats, budgets=(5, 25, 100), labels=("default", "dense")):
    """Bare vs bookkept (the planner's history every iteration + snapshot at 5), runs alternated so both
    see the same machine load; the ratio is the bookkeeping's cost."""
    field = fields()[1][1]
    for label, kw in (("default", {}), ("dense", DENSE)):
        if label not in labels:
            continue
        for it in budgets:
            cfgs = {"bare": OptimizeConfig(iterations=it, device=device, snapshot_iterations=(), record_stride=10**6, **kw),
                    "bookkept": OptimizeConfig(iterations=it, device=device, snapshot_iterations=(5, 25), **kw)}
            runs = {k: [] for k in cfgs}
            for r in range(repeats + 1):  # the first round warms up
                for name in (cfgs if r % 2 == 0 else reversed(cfgs)):
                    res = optimize(seeds(device=device), START, GOAL, field, cfgs[name], torch.Generator().manual_seed(0))
                    if r:
                        runs[name].append(res)
            t = {k: statistics.median(r.time_s for r in v) for k, v in runs.items()}
            s = runs["bookkept"][-1].summary()
            book = statistics.median(getattr(r, "bookkeeping_time_s", float("nan")) for r in runs["bookkept"])
            print(f"optimize {label:7s} {it:3d} it: bare {t['bare'] * 1e3:7.1f} ms  bookkept {t['bookkept'] * 1e3:7.1f} ms "
                  f"({100 * (t['bookkept'] / t['bare'] - 1):+5.1f} %; own bookkeeping clock {book * 1e3:5.1f} ms)  "
                  f"(particle {s['particle_time_s'] * 1e3:5.1f}, L-BFGS {s['lbfgs_time_s'] * 1e3:6.1f})  "
                  f"evals {s['evaluations']:3d}  feasible {s['num_feasible']:2d}/10  best cost {s['best_cost']:.4f}",
                  flush=True)


def spread_seeds(S=10, T=128):
    """Linear seeds bent by a different smooth bump each (0.6 rad at most): seeds that need different steps."""
    bump = torch.sin(torch.linspace(0, torch.pi, T))[:, None]  # (T, 1)
    offsets = 0.6 * (2 * torch.rand(S, 1, 6, generator=torch.Generator().manual_seed(1)) - 1)
    return seeds(S, T) + bump * offsets


def bench_torch_lbfgs(iterations=25):
    field = fields()[1][1]
    cfg = OptimizeConfig(iterations=iterations, particle_iterations=0, snapshot_iterations=(), record_stride=10**6)
    t = time.perf_counter()
    ours = optimize(spread_seeds(), START, GOAL, field, cfg)
    t_ours = time.perf_counter() - t
    cost = TrajectoryCost(load_ur5e(), field, START, GOAL, cfg, 128, torch.device("cpu"), torch.float32)
    prob = _Problem(cost, cfg, 128)
    x = prob.from_q(spread_seeds()).clone().requires_grad_(True)
    opt = torch.optim.LBFGS([x], lr=1.0, max_iter=iterations, history_size=cfg.lbfgs_history,
                            line_search_fn="strong_wolfe", tolerance_grad=1e-9, tolerance_change=1e-12)
    n_eval = [0]

    def closure():
        opt.zero_grad()
        n_eval[0] += 1
        total = cost.total(prob.to_q(x))[0].sum()
        total.backward()
        return total

    t = time.perf_counter()
    opt.step(closure)
    t_torch = time.perf_counter() - t
    with torch.no_grad():
        q = prob.to_q(x)
        c_torch = cost.evaluate(q).total
        feas_torch = cost.feasibility(q)["feasible"]
    print(f"batched L-BFGS    {iterations} it (no particles): {t_ours * 1e3:7.1f} ms evals {ours.evaluations:4d} "
          f"mean cost {ours.cost.mean():.4f} worst {ours.cost.max():.4f} feasible {int(ours.feasible.sum())}/10")
    print(f"torch.optim.LBFGS {iterations} it (no particles): {t_torch * 1e3:7.1f} ms evals {n_eval[0]:4d} "
          f"mean cost {c_torch.mean():.4f} worst {c_torch.max():.4f} feasible {int(feas_torch.sum())}/10")


def _timed(fn, repeats: int) -> float:
    for _ in range(5):
        fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats


def bench_kernels(rounds: int = 5, repeats: int = 200) -> None:
    from fmlog.optimize.basis import along_time
    from fmlog.optimize.cost import difference_matrix
    from fmlog.optimize.feasibility import capsule_geometry
    from fmlog.robot.kinematics import _chain_3x4, _chain_3x4_fused, dh_link_transforms_3x4, frames_3x4

    gen = torch.Generator().manual_seed(0)
    D = torch.as_tensor(difference_matrix(128, 0.05), dtype=torch.float32)  # (378, 128)
    q = torch.randn(10, 128, 6, generator=gen)
    geo = capsule_geometry(load_ur5e(), torch.device("cpu"), torch.float32)
    F = frames_3x4(torch.randn(1280, 6, generator=gen))
    link, x = geo.sphere_link, geo.sphere_centre

    def per_point():
        Fl = F[:, link]
        return (Fl[..., :3] @ x.unsqueeze(-1)).squeeze(-1) + Fl[..., 3]

    A = dh_link_transforms_3x4(torch.randn(10, 33, 6, generator=gen))
    eye = torch.eye(3, 4).expand(10, 33, 3, 4)
    pairs = {
        "along_time(diff, q) vs diff @ q": (lambda: along_time(D, q), lambda: D @ q),
        "LinkPoints.in_base vs per-point (3,3)x(3,)": (lambda: geo.sphere_points.in_base(F), per_point),
        "FK chain: broadcast (compiled form) vs bmm": (lambda: _chain_3x4_fused(A), lambda: _chain_3x4(A, eye, torch.stack)),
    }
    print(f"kernels, eager, {torch.get_num_threads()} threads: median of {rounds} rounds x {repeats} calls [us]")
    for name, (ours, plain) in pairs.items():
        a, b = [], []
        for _ in range(rounds):
            a.append(_timed(ours, repeats))
            b.append(_timed(plain, repeats))
        ma, mb = statistics.median(a), statistics.median(b)
        print(f"  {name:45s} {ma * 1e6:8.1f} vs {mb * 1e6:8.1f}  ratio {ma / mb:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", choices=("cost", "iterations", "lbfgs", "kernels"), default=None)
    ap.add_argument("--budgets", default="5,25,100", help="iteration budgets of the bare/bookkept comparison")
    ap.add_argument("--labels", default="default,dense", help="collision sampling settings compared")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, device {args.device}, {torch.get_num_threads()} threads")
    if args.only in (None, "cost"):
        bench_cost(args.device)
    if args.only in (None, "iterations"):
        bench_iterations(args.device, args.repeats, tuple(int(b) for b in args.budgets.split(",")),
                         tuple(args.labels.split(",")))
    if args.device == "cpu" and args.only in (None, "lbfgs"):
        bench_torch_lbfgs()
    if args.device == "cpu" and args.only in (None, "kernels"):
        bench_kernels()


if __name__ == "__main__":
    main()
