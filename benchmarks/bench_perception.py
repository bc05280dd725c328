"""Benchmark the perception stages on the scene suite: render -> segment -> reconstruct.

Prints, per scene family: time per rendered image, self-filter vs mask agreement and robot IoU,
reconstruction coverage / false volume against the true primitives (per single view, on the
reconstruction grid) for a few band depths, and the one-view perception time (segment +
reconstruct + SDF) of the reconstructions timed side by side on the same views, interleaved:
"old" (band only, the voxel-surface mesh: the reconstruction before issue 14), "new" (carved band,
robot freed at start and goal, open3d TSDF mesh cleaned with trimesh, built on the mesh thread
beside the SDF), "new, mesh serial" (the same, mesh on the calling thread), "new, 2 cm mesh",
"new, no mesh" and "new, unknown space" (the new one also handing the optimizer the never-seen space,
issue 29).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_perception.py --problems 4 --views 1 --width 160 --height 120
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
import open3d  # noqa: F401  (imported up front: its ~2 s import is not a per-view cost)

from fmlog.check import configs_in_collision
from fmlog.reconstruct import ObservedView, ReconstructConfig, reconstruct, score_reconstruction
from fmlog.render import RenderConfig, render
from fmlog.scene import sample_problem
from fmlog.segment import SegmentConfig, segment


PARTS = ("occupancy_s", "carve_s", "mesh_s", "sdf_s", "unknown_s")


def _fmt(values) -> str:
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return f"{a.mean():.3f} (p10 {np.percentile(a, 10):.3f})" if len(a) else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=50, help="problems per family")
    ap.add_argument("--families", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7])
    ap.add_argument("--views", type=int, default=2, help="views per problem scored for segment/reconstruct")
    ap.add_argument("--extrude", type=float, nargs="+", default=[0.05, 0.1, 0.2], help="band depths scored [m]")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--margins", type=float, nargs="+", default=[0.005, 0.01, 0.02])
    args = ap.parse_args()

    rcfg, scfg = RenderConfig(width=args.width, height=args.height), SegmentConfig()
    timed = {"old": ReconstructConfig(method="extrude", mesh_method="voxels"), "new": ReconstructConfig(),
             "new, mesh serial": ReconstructConfig(mesh_thread=False),
             "new, 2 cm mesh": ReconstructConfig(mesh_voxel_m=0.02, mesh_trunc_m=0.04),
             "new, no mesh": ReconstructConfig(mesh_method="none"),
             "new, unknown space": ReconstructConfig(unknown_space=True)}
    stats: dict[int, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for env in args.families:
        st = stats[env]
        for seed in range(args.problems):
            problem = sample_problem(env, seed, in_collision=configs_in_collision)
            rng = np.random.default_rng(seed)
            res = render(problem, rcfg, rng)
            st["image_s"] += res.image_s
            st["tries"].append(res.summary()["tries"] / len(res.views))
            for v in res.views[: args.views]:
                for m in args.margins:
                    s = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, problem.start_rad,
                                SegmentConfig(self_filter_margin_m=m), rng)
                    st[f"agree@{m}"].append(s.agreement)
                    st[f"iou@{m}"].append(s.robot_iou)
                s = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, problem.start_rad, scfg, rng)
                ov = ObservedView(v.depth_m, v.K, v.T_base_cam, s.obstacle_xyz_m)
                st["segment_s"].append(s.time_s)
                for name, cfg in timed.items():  # interleaved, so machine load hits all alike
                    q = None if cfg.method == "extrude" else np.stack([problem.start_rad, problem.goal_rad])
                    r = reconstruct([ov], cfg, robot_q_rad=q)
                    st[f"perception_s/{name}"].append(s.time_s + r.time_s)
                    for part in PARTS:
                        st[f"{part}/{name}"].append(getattr(r, part, 0.0))
                for e in args.extrude:
                    cfg = ReconstructConfig(band_m=e, mesh_method="none")
                    occ = reconstruct([ov], cfg, robot_q_rad=np.stack([problem.start_rad, problem.goal_rad])).occupancy
                    sc = score_reconstruction(occ, problem.obstacles, cfg)
                    st[f"cov@{e}"].append(sc["coverage"])
                    st[f"objcov@{e}"].append(sc.get("object_coverage", np.nan))
                    st[f"false@{e}"].append(sc["false_volume"])
                    st[f"falsestrict@{e}"].append(sc["false_volume_strict"])
        n = len(st["segment_s"])
        print(f"\n== family {env}: {args.problems} problems, {n} views scored ==")
        print(f"render: {1e3 * np.mean(st['image_s']):.1f} ms per {args.width}x{args.height} image (median "
              f"{1e3 * np.median(st['image_s']):.1f}), {np.mean(st['tries']):.2f} tries per camera")
        for m in args.margins:
            print(f"self-filter margin {m * 100:.1f} cm: agreement {_fmt(st[f'agree@{m}'])}, robot IoU {_fmt(st[f'iou@{m}'])}")
        for e in args.extrude:
            print(f"band {e * 100:.0f} cm: coverage {_fmt(st[f'cov@{e}'])}, objects (no table) {_fmt(st[f'objcov@{e}'])}, "
                  f"false volume {_fmt(st[f'false@{e}'])}, strict {_fmt(st[f'falsestrict@{e}'])}")
    print(f"\none view, segment + reconstruct + SDF [ms], all families, segment median "
          f"{1e3 * np.median(np.concatenate([stats[e]['segment_s'] for e in stats])):.1f}:")
    for name in timed:
        allp = np.concatenate([stats[e][f"perception_s/{name}"] for e in stats])
        parts = "  ".join(f"{p.removesuffix('_s')} {1e3 * np.median(np.concatenate([stats[e][f'{p}/{name}'] for e in stats])):.1f}"
                          for p in PARTS)
        print(f"  {name:18s} median {1e3 * np.median(allp):6.1f}  p90 {1e3 * np.percentile(allp, 90):6.1f}  "
              f"min {1e3 * allp.min():6.1f}   ({parts})")


if __name__ == "__main__":
    main()
