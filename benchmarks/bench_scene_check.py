"""Benchmark of the scene suite and the checker (prints figures; run with OMP_NUM_THREADS=1).

Per family over N problems: the share whose straight joint-space line start->goal (128 waypoints)
is infeasible by the ground truth, and the sampling time per problem. Then the checker's time on
128-waypoint trajectories, free and colliding.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scene_check.py [N]
"""

import sys
import time

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.check import check
from fmlog.scene import FAMILY_NAMES, sample_problem


def main(n: int = 100) -> None:
    colliding, free = [], []
    print(f"{'env':>3} {'family':<9} {'straight infeasible':>19} {'sample ms mean':>15} {'median':>7} {'max':>7}")
    for env, name in FAMILY_NAMES.items():
        times, infeasible = [], []
        for seed in range(n):
            t0 = time.perf_counter()
            p = sample_problem(env, seed, in_collision=configs_in_collision)
            times.append(time.perf_counter() - t0)
            traj = np.linspace(p.start_rad, p.goal_rad, 128)
            v = check(p, traj)
            infeasible.append(not v.feasible)
            (free if v.collision_free else colliding).append((p, traj))
        t = np.array(times) * 1e3
        print(f"{env:>3} {name:<9} {np.mean(infeasible):>18.0%} {t.mean():>15.1f} {np.median(t):>7.1f} {t.max():>7.1f}")
    # free trajectories: the start held still then a tiny motion (collision free by construction of start)
    still = [(p, np.linspace(p.start_rad, p.start_rad + 0.002, 128)) for p, _ in colliding[:200]] + free
    for label, items in (("colliding (straight lines)", colliding[:300]), ("free", still[:300])):
        ts, fr = [], []
        for p, traj in items:
            check(p, traj)  # warm the per-scene collision world
            t0 = time.perf_counter()
            v = check(p, traj)
            ts.append(time.perf_counter() - t0)
            fr.append(v.collision_free)
        ts = np.array(ts) * 1e3
        print(f"checker, 128 waypoints, {label}: n={len(ts)} mean {ts.mean():.2f} ms, median {np.median(ts):.2f} ms, p95 {np.percentile(ts, 95):.2f} ms, collision-free share {np.mean(fr):.2f}")
    # moving free trajectories through the clutter: straight lines that happen to be free
    if free:
        ts = []
        for p, traj in free[:300]:
            t0 = time.perf_counter()
            check(p, traj)
            ts.append(time.perf_counter() - t0)
        ts = np.array(ts) * 1e3
        print(f"checker, 128 waypoints, free straight lines start->goal: n={len(ts)} mean {ts.mean():.2f} ms, median {np.median(ts):.2f} ms")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
