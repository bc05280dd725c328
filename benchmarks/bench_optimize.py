"""Benchmark of fmlog.optimize on 2 CPU threads (prints figures; not a test).

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_optimize.py

1. one cost + gradient evaluation, 10 seeds x 128 x 6, PrimitiveSdf and VoxelSdf 64^3;
2. optimize() wall time at 5 / 25 / 100 iterations (10 identical linear seeds, box on the line);
3. batched L-BFGS (per-seed Armijo) vs torch.optim.LBFGS (one problem, shared strong-Wolfe search).
"""

from __future__ import annotations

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


def seeds(S=10, T=128):
    return (START + (GOAL - START) * torch.linspace(0, 1, T)[:, None]).expand(S, T, 6).clone()


def timeit(fn, n=20):
    for _ in range(3):
        fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def bench_cost():
    prim = PrimitiveSdf(OBSTACLES)
    vox = from_primitives_grid(OBSTACLES, (-1.0, -1.0, -0.2), 2.0 / 64, (64, 64, 64))
    q0 = seeds() + 0.01 * torch.randn(10, 128, 6, generator=torch.Generator().manual_seed(0))
    for name, field in (("PrimitiveSdf", prim), ("VoxelSdf 64^3", vox)):
        cost = TrajectoryCost(load_ur5e(), field, START, GOAL, OptimizeConfig(), 128, torch.device("cpu"), torch.float32)

        def fg():
            q = q0.clone().requires_grad_(True)
            cost.total(q)[0].sum().backward()

        def f():
            with torch.no_grad():
                cost.total(q0)

        print(f"cost+grad {name:14s}: {timeit(fg) * 1e3:7.2f} ms   cost only: {timeit(f) * 1e3:7.2f} ms")


def bench_iterations():
    field = PrimitiveSdf(OBSTACLES)
    for it in (0, 5, 25, 100):
        res = optimize(seeds(), START, GOAL, field, OptimizeConfig(iterations=it), torch.Generator().manual_seed(0))
        s = res.summary()
        print(f"optimize {it:3d} it: {s['time_s'] * 1e3:8.1f} ms  evals {s['evaluations']:4d}  "
              f"feasible {s['num_feasible']:2d}/10  best cost {s['best_cost']:.4f}")


def bench_torch_lbfgs(iterations=25):
    field = PrimitiveSdf(OBSTACLES)
    cfg = OptimizeConfig(iterations=iterations, particle_iterations=0)
    t = time.perf_counter()
    ours = optimize(seeds(), START, GOAL, field, cfg)
    t_ours = time.perf_counter() - t
    cost = TrajectoryCost(load_ur5e(), field, START, GOAL, cfg, 128, torch.device("cpu"), torch.float32)
    prob = _Problem(cost, cfg, 128)
    x = prob.from_q(seeds()).clone().requires_grad_(True)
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
        c_torch = cost.total(q)[0]
        feas_torch = cost.feasibility(q)["feasible"]
    print(f"batched L-BFGS   {iterations} it: {t_ours * 1e3:8.1f} ms evals {ours.evaluations:4d} "
          f"mean cost {ours.cost.mean():.4f} feasible {int(ours.feasible.sum())}/10")
    print(f"torch.optim.LBFGS {iterations} it: {t_torch * 1e3:8.1f} ms evals {n_eval[0]:4d} "
          f"mean cost {c_torch.mean():.4f} feasible {int(feas_torch.sum())}/10")


if __name__ == "__main__":
    torch.set_num_threads(2)
    bench_cost()
    bench_iterations()
    bench_torch_lbfgs()
