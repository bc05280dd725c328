"""Benchmark of fmlog.optimize on 2 CPU threads (prints figures; not a test).

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_optimize.py [THREADS]

"legacy" rows use the settings before issue #5 (32 control points, collision at every waypoint,
no swept term); THREADS (default 2) sets torch's threads (1 is much faster on a loaded machine).

1. one cost + gradient evaluation, 10 seeds x 128 x 6, PrimitiveSdf and VoxelSdf 64^3;
2. optimize() wall time at 5 / 25 / 100 iterations (10 identical linear seeds, box on the line);
3. batched L-BFGS (per-seed Armijo) vs torch.optim.LBFGS (one problem, shared strong-Wolfe search).
"""

from __future__ import annotations

import itertools
import sys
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


LEGACY = dict(num_control_points=32, collision_time_stride=1, swept_collision=False)  # the settings before issue #5


def config(**kw):
    """OptimizeConfig(**kw), the legacy fields dropped when this tree's config lacks them (old-code runs)."""
    import dataclasses

    names = {f.name for f in dataclasses.fields(OptimizeConfig)}
    return OptimizeConfig(**{k: v for k, v in kw.items() if k in names})


def bench_cost():
    prim = PrimitiveSdf(OBSTACLES)
    vox = from_primitives_grid(OBSTACLES, (-1.0, -1.0, -0.2), 2.0 / 64, (64, 64, 64))
    q0 = seeds() + 0.01 * torch.randn(10, 128, 6, generator=torch.Generator().manual_seed(0))
    for (name, field), (label, kw) in itertools.product((("PrimitiveSdf", prim), ("VoxelSdf 64^3", vox)),
                                                        (("legacy", LEGACY), ("default", {}))):
        name = f"{name} {label}"
        cost = TrajectoryCost(load_ur5e(), field, START, GOAL, config(**kw), 128, torch.device("cpu"), torch.float32)

        def fg():
            q = q0.clone().requires_grad_(True)
            cost.total(q)[0].sum().backward()

        def f():
            with torch.no_grad():
                cost.total(q0)

        print(f"cost+grad {name:22s}: {timeit(fg) * 1e3:7.2f} ms   cost only: {timeit(f) * 1e3:7.2f} ms")


def bench_iterations():
    field = PrimitiveSdf(OBSTACLES)
    for (label, kw), it in itertools.product((("legacy", LEGACY), ("default", {})), (0, 5, 25, 100)):
        res = optimize(seeds(), START, GOAL, field, config(iterations=it, **kw), torch.Generator().manual_seed(0))
        s = res.summary()
        print(f"optimize {label:7s} {it:3d} it: {s['time_s'] * 1e3:8.1f} ms  evals {s['evaluations']:4d}  "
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
    torch.set_num_threads(int(sys.argv[1]) if len(sys.argv) > 1 else 2)
    bench_cost()
    bench_iterations()
    bench_torch_lbfgs()
