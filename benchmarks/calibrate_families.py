"""How hard each scene family is: the per-family calibration table.

    .venv/bin/python benchmarks/calibrate_families.py [--envs 1..7] [--per-env 20] [--seed 5000]

For sampled problems (env, seed) with seed in [--seed, --seed + --per-env) of each env it reports
(with 95 % Wilson intervals):
- `line_infeasible`: the share of problems whose straight joint-space line (the `linear` seed)
  fails the ground-truth checker (target >= 50 %);
- `linear_batch@25`: the share solved by `linear-batch` (10 seeds) after 25 optimizer iterations on
  the collision field perceived from one camera, exactly as `fmlog eval` plans (target 40-80 %).
A figure-printing script, not a test.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import torch

from fmlog.check import configs_in_collision
from fmlog.batch.eval import EvalConfig
from fmlog.batch.expert_problem import problem_seed
from fmlog.cli.generate import parse_envs
from fmlog.plan.plan import perceive, seed_and_optimize
from fmlog.plan.rng import StageSeeds
from fmlog.record import NullRecorder
from fmlog.scene import sample_problem
from fmlog.seed import make_initializer


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a share k/n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def measure(env: int, seed: int, config: EvalConfig, init) -> tuple[bool, bool]:
    """(straight line infeasible, linear-batch solves at 25 iterations) of problem (env, seed)."""
    problem = sample_problem(env, seed, in_collision=configs_in_collision)
    seeds = StageSeeds.derive(problem_seed(env, seed))
    rec = NullRecorder()
    pc = config.plan_config("linear-batch")
    perception = perceive(problem, pc, rec, seeds)
    out = seed_and_optimize(problem, perception, pc, rec, seeds, initializer=init, budgets=(0, 25))
    return not bool(out.by_budget[0].feasible[0]), bool(out.by_budget[25].success)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", default="1..7")
    ap.add_argument("--per-env", type=int, default=20)
    ap.add_argument("--seed", type=int, default=5000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    config = EvalConfig(inits=("linear-batch",), budgets=(0, 25))
    init = make_initializer("linear-batch")
    print(f"{'env':<4} {'n':>3} {'line_infeasible':>22} {'linear_batch@25':>22} {'s/problem':>9}")
    for env in parse_envs(args.envs):
        t0 = time.perf_counter()
        res = np.array([measure(env, s, config, init) for s in range(args.seed, args.seed + args.per_env)])
        n = len(res)
        cells = []
        for col in (0, 1):
            k = int(res[:, col].sum())
            lo, hi = wilson(k, n)
            cells.append(f"{100 * k / n:5.0f} % [{100 * lo:3.0f}, {100 * hi:3.0f}]")
        print(f"{env:<4} {n:>3} {cells[0]:>22} {cells[1]:>22} {(time.perf_counter() - t0) / n:9.2f}", flush=True)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
