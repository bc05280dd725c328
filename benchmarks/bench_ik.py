"""Benchmark of fmlog.robot.ik on this CPU (prints figures; not a test).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_ik.py [--poses 1000] [--restarts 64] [--threads 1]

Poses: tool0 poses from FK of random valid configurations (inside the limits, no self-contact, clear
of the table top). Each pose is solved with the collision filter of the ground-truth checker (table
box + self-collision), as the planner does. A pose is solved when at least one distinct
collision-free solution comes back; errors are re-measured on pytorch-kinematics' URDF chain.
Rows, side by side in one run. The machine is shared: compare ratios, read the load average, and
read "cpu ms" (process CPU time per pose, which a loaded machine inflates far less than wall time):
1. `solve_ik`, one pose per call (the planner's use), DH fast path;
2. `solve_ik`, 100 poses per call, DH fast path;
3. `solve_ik`, 100 poses per call, on pytorch-kinematics' chain and Jacobian (`kinematics="urdf"`);
4. pytorch-kinematics' own `PseudoInverseIK` (same restarts and limits, 100 poses per call, 40
   iterations), a reference point.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pytorch_kinematics as pk
import torch

from fmlog.check import configs_in_collision
from fmlog.robot import load_ur5e
from fmlog.robot.ik import IkConfig, solve_ik
from fmlog.robot.reference import urdf_chain, urdf_link_poses
from fmlog.scene.types import Obstacle

TABLE = (Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table"),)


def valid_targets(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4, 4) T_base_tool0 of random collision-free configurations."""
    lim = load_ur5e().joint_limits
    out = []
    while sum(len(x) for x in out) < n:
        q = rng.uniform(lim[:, 0], lim[:, 1], (4 * n, 6))
        out.append(q[~configs_in_collision(TABLE, q)])
    return load_ur5e().fk(np.concatenate(out)[:n])


def reached_errors(q: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    reached = urdf_link_poses(torch.from_numpy(q))[:, 6].numpy()
    pos = np.linalg.norm(reached[:, :3, 3] - T[:, :3, 3], axis=-1)
    cos = (np.einsum("mij,mij->m", reached[:, :3, :3], T[:, :3, :3]) - 1.0) / 2.0
    return pos, np.arccos(np.clip(cos, -1.0, 1.0))


def run_ours(T: np.ndarray, cfg: IkConfig, batch: int, seed: int) -> dict:
    g = torch.Generator().manual_seed(seed)
    is_valid = lambda q: ~configs_in_collision(TABLE, q)  # noqa: E731
    solve_ik(T[:1], cfg, g, is_valid)  # warm-up
    t0, c0 = time.perf_counter(), time.process_time()
    results = [solve_ik(T[s:s + batch], cfg, g, is_valid) for s in range(0, len(T), batch)]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    pos, rot = zip(*(reached_errors(r.q_rad, T[s:s + batch][r.pose_index])
                     for s, r in zip(range(0, len(T), batch), results)))
    n = len(T)
    return dict(solved=np.concatenate([r.solved for r in results]).mean(), pos=np.concatenate(pos).max(),
                rot=np.concatenate(rot).max(), wall_ms=wall / n * 1e3, cpu_ms=cpu / n * 1e3,
                solve_ms=sum(r.solve_time_s for r in results) / n * 1e3,
                filter_ms=sum(r.filter_time_s for r in results) / n * 1e3,
                sol=sum(len(r.q_rad) for r in results) / n)


def run_pk(T: np.ndarray, restarts: int, batch: int, seed: int) -> dict:
    torch.manual_seed(seed)
    chain = urdf_chain()
    lim = torch.as_tensor(load_ur5e().joint_limits)
    solved, pos, rot = [], [], []
    wall = cpu = 0.0
    for s in range(0, len(T), batch):
        t0, c0 = time.perf_counter(), time.process_time()
        ik = pk.PseudoInverseIK(chain, num_retries=restarts, joint_limits=lim, max_iterations=40,
                                pos_tolerance=1e-4, rot_tolerance=1e-3, early_stopping_no_improvement=None)
        Tb = T[s:s + batch]
        sol = ik.solve(pk.Transform3d(matrix=torch.from_numpy(Tb)))
        ok = sol.converged.numpy()
        q = sol.solutions.numpy()[ok]
        free = ~configs_in_collision(TABLE, q)
        wall, cpu = wall + time.perf_counter() - t0, cpu + time.process_time() - c0
        idx = np.nonzero(ok)[0][free]
        solved.append(np.bincount(idx, minlength=len(Tb)) > 0)
        p, r = reached_errors(q[free], Tb[idx])
        pos.append(p)
        rot.append(r)
    n = len(T)
    return dict(solved=np.concatenate(solved).mean(), pos=np.concatenate(pos).max(), rot=np.concatenate(rot).max(),
                wall_ms=wall / n * 1e3, cpu_ms=cpu / n * 1e3, solve_ms=float("nan"), filter_ms=float("nan"),
                sol=float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--restarts", type=int, default=64)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    T = valid_targets(args.poses, np.random.default_rng(args.seed))
    load = os.getloadavg()
    cfg = IkConfig(num_restarts=args.restarts)
    rows = [("solve_ik dh, 1 pose/call", run_ours(T, cfg, 1, args.seed)),
            ("solve_ik dh, 100 poses/call", run_ours(T, cfg, 100, args.seed)),
            ("solve_ik urdf (pk Jacobian), 100/call", run_ours(T, IkConfig(num_restarts=args.restarts, kinematics="urdf"),
                                                            100, args.seed)),
            ("pk PseudoInverseIK, 100/call", run_pk(T, args.restarts, 100, args.seed))]
    print(f"{args.poses} poses, {args.restarts} restarts, {args.threads} thread(s); "
          f"load average before {load[0]:.2f}, after {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'method':40s} {'solved':>8s} {'max pos mm':>10s} {'max rot rad':>11s} {'wall ms':>8s} {'cpu ms':>7s} "
          f"{'solve':>7s} {'filter':>7s} {'sol/pose':>8s}   (ms per pose; solve + filter = wall)")
    for name, r in rows:
        print(f"{name:40s} {100 * r['solved']:7.1f}% {1e3 * r['pos']:10.4f} {r['rot']:11.6f} {r['wall_ms']:8.2f} {r['cpu_ms']:7.2f} "
              f"{r['solve_ms']:7.2f} {r['filter_ms']:7.2f} {r['sol']:8.1f}")


if __name__ == "__main__":
    main()
