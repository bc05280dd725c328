"""Test fixture: a small, self-contained example recording (boxes on a table, three ray-cast
cameras, seeds, optimizer iterations and metrics), for the recorder's tests and for looking at the
viewer layout.

`python tests/record/record_example.py OUT_DIR` writes OUT_DIR/example.{mcap,rrd}.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from fmlog.record import topics as tp
from fmlog.robot import load_ur5e
from fmlog.scene.types import NUM_WAYPOINTS, Obstacle, Problem


def example_problem() -> Problem:
    obstacles = (
        Obstacle("box", (1.6, 1.2, 0.04), (0.2, 0.0, -0.02), name="table"),
        Obstacle("box", (0.18, 0.18, 0.36), (0.45, 0.25, 0.18), name="box_a"),
        Obstacle("box", (0.30, 0.12, 0.20), (0.35, -0.35, 0.10), name="box_b"),
        Obstacle("box", (0.10, 0.50, 0.06), (0.55, 0.0, 0.55), name="shelf"),
    )
    return Problem(env=1, seed=0, obstacles=obstacles, start_rad=np.zeros(6),
                   goal_rad=np.array([0.9, -1.1, 1.3, -0.6, -1.2, 0.0]))


def look_at(eye, target) -> np.ndarray:
    """T_base_cam (4, 4), camera axes RDF (x right, y down, z forward)."""
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = eye
    return T


def raycast(problem: Problem, K, T_base_cam, h: int, w: int, q_rad) -> tuple[np.ndarray, np.ndarray]:
    """Depth [m] (H, W) float32 and class ids (0 background, 1 robot, 2 obstacle) of boxes + robot spheres."""
    v, u = np.mgrid[0:h, 0:w] + 0.5
    rays_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1).reshape(-1, 3)
    d = rays_cam @ T_base_cam[:3, :3].T  # (H*W, 3) base frame, z_cam = 1
    o = T_base_cam[:3, 3]
    depth, label = np.full(len(d), np.inf), np.zeros(len(d), np.int32)
    for ob in problem.obstacles:  # slab test in the box frame
        T = ob.T_base_obstacle()
        oo, dd = (o - T[:3, 3]) @ T[:3, :3], d @ T[:3, :3]
        half = np.asarray(ob.size_m) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - oo) / dd, (half - oo) / dd
        tn, tf = np.nanmax(np.minimum(t1, t2), -1), np.nanmin(np.maximum(t1, t2), -1)
        hit = (tn <= tf) & (tn > 0) & (tn < depth)
        depth[hit], label[hit] = tn[hit], 2
    sph = np.asarray(load_ur5e().spheres(np.asarray(q_rad)))  # (K, 4)
    for c, r in zip(sph[:, :3], sph[:, 3]):
        oc = o - c
        b, cc = d @ oc, oc @ oc - r * r
        a = np.einsum("ij,ij->i", d, d)
        disc = b * b - a * cc
        t = (-b - np.sqrt(np.maximum(disc, 0))) / a
        hit = (disc > 0) & (t > 0) & (t < depth)
        depth[hit], label[hit] = t[hit], 1
    depth[~np.isfinite(depth)] = 0.0
    return depth.reshape(h, w).astype(np.float32), label.reshape(h, w)


def write_example(out_dir, name: str = "example", rerun: bool = True, seed: int = 0) -> list[Path]:
    from fmlog.record import Recorder

    rng = np.random.default_rng(seed)
    problem, robot = example_problem(), load_ur5e()
    h, w = 120, 160
    K = np.array([[140.0, 0, w / 2], [0, 140.0, h / 2], [0, 0, 1]])
    eyes = [(1.6, 0.9, 1.0), (1.6, -0.9, 1.0), (-0.4, 1.4, 1.2)]
    with Recorder(out_dir, name=name, metadata={"config": {"example": True, "cameras": 3}, "seeds": {"rng": seed}},
                  rerun=rerun) as rec, rec.set_problem(problem.problem_id):
        with rec.stage("scene"):
            rec.scene(problem)
        clouds, labels = [], []
        with rec.stage("render"):
            for i, eye in enumerate(eyes):
                T = look_at(np.array(eye), (0.3, 0.0, 0.2))
                depth, seg = raycast(problem, K, T, h, w, problem.start_rad)
                rec.camera(i, depth, seg, K, T)
                v, u = np.nonzero(depth > 0)
                z = depth[v, u]
                pc = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0] * z, (v + 0.5 - K[1, 2]) / K[1, 1] * z, z], -1)
                clouds.append(pc @ T[:3, :3].T + T[:3, 3])
                labels.append((seg[v, u] == 1).astype(np.int32))
        with rec.stage("segment"):
            xyz, lab = np.concatenate(clouds).astype(np.float32), np.concatenate(labels)
            keep = (xyz[:, 2] > 0.005)  # drop the table top
            rec.points(tp.PERCEPTION_POINTS_FULL, xyz, lab)
            idx = rng.choice(np.flatnonzero(keep), 1024, replace=False)
            rec.points(tp.PERCEPTION_POINTS, xyz[idx], lab[idx])
        with rec.stage("seed"):
            s = np.linspace(0, 1, NUM_WAYPOINTS)[None, :, None]
            q = problem.start_rad + s * (problem.goal_rad - problem.start_rad)  # (1, T, D)
            bump = np.sin(np.pi * s) * rng.normal(0, 0.4, (8, 1, 6))
            seeds = (q + bump).astype(np.float32)  # (S, T, D)
            rec.trajectories(tp.SEED_TRAJECTORIES, seeds, None, initializer="example")
        with rec.stage("optimize"):
            for it in range(30):
                cost = np.exp(-it / 8) * (1 + rng.random(8)) + 0.05 * rng.random(8)
                rec.iterate(it, cost, {"collision": cost * 0.6, "smooth": cost * 0.4})
            result = (q + bump * 0.3).astype(np.float32)
            rec.trajectories(tp.OPTIMIZE_RESULT, result, np.asarray(robot.fk(result))[..., :3, 3])
            rec.metrics("optimize", {"iterations": 30, "final_cost": float(cost.min()), "converged": True})
        rec.log("example recording written")
        return rec.paths


if __name__ == "__main__":
    print(write_example(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("recordings/example")))
