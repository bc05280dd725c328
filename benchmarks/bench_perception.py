"""Benchmark the perception stages on the scene suite: render -> segment -> reconstruct.

Prints, per scene family: time per rendered 320x240 image, self-filter vs mask agreement and robot
IoU, reconstruction coverage / false volume against the true primitives (per single view, on the
reconstruction grid) for a few extrusion depths, and the one-view perception time
(segment + reconstruct + SDF, with and without the visualization mesh).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_perception.py --problems 50 --views 2
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.reconstruct import ReconstructConfig, reconstruct, score_reconstruction
from fmlog.render import RenderConfig, render
from fmlog.scene import sample_problem
from fmlog.segment import SegmentConfig, segment


def _fmt(values) -> str:
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return f"{a.mean():.3f} (p10 {np.percentile(a, 10):.3f})" if len(a) else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=50, help="problems per family")
    ap.add_argument("--families", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7])
    ap.add_argument("--views", type=int, default=2, help="views per problem scored for segment/reconstruct")
    ap.add_argument("--extrude", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    ap.add_argument("--margins", type=float, nargs="+", default=[0.005, 0.01, 0.02])
    args = ap.parse_args()

    rcfg, scfg = RenderConfig(), SegmentConfig()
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
                t0 = time.perf_counter()
                s = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, problem.start_rad, scfg, rng)
                r = reconstruct(s.obstacle_xyz_m, v.T_base_cam, ReconstructConfig(build_mesh=False))
                st["perception_s"].append(time.perf_counter() - t0)
                st["segment_s"].append(s.time_s)
                st["occupancy_s"].append(r.occupancy_s)
                st["sdf_s"].append(r.sdf_s)
                rm = reconstruct(s.obstacle_xyz_m, v.T_base_cam, ReconstructConfig())
                st["mesh_s"].append(rm.mesh_s)
                for e in args.extrude:
                    cfg = ReconstructConfig(extrude_m=e, build_mesh=False)
                    occ = reconstruct(s.obstacle_xyz_m, v.T_base_cam, cfg).occupancy
                    sc = score_reconstruction(occ, problem.obstacles, cfg)
                    st[f"cov@{e}"].append(sc["coverage"])
                    st[f"objcov@{e}"].append(sc.get("object_coverage", np.nan))
                    st[f"false@{e}"].append(sc["false_volume"])
                    st[f"falsestrict@{e}"].append(sc["false_volume_strict"])
        n = len(st["perception_s"])
        print(f"\n== family {env}: {args.problems} problems, {n} views scored ==")
        print(f"render: {1e3 * np.mean(st['image_s']):.1f} ms per 320x240 image (median "
              f"{1e3 * np.median(st['image_s']):.1f}), {np.mean(st['tries']):.2f} tries per camera")
        for m in args.margins:
            print(f"self-filter margin {m * 100:.1f} cm: agreement {_fmt(st[f'agree@{m}'])}, robot IoU {_fmt(st[f'iou@{m}'])}")
        for e in args.extrude:
            print(f"extrude {e * 100:.0f} cm: coverage {_fmt(st[f'cov@{e}'])}, objects (no table) {_fmt(st[f'objcov@{e}'])}, "
                  f"false volume {_fmt(st[f'false@{e}'])}, strict {_fmt(st[f'falsestrict@{e}'])}")
        print(f"one view, segment + reconstruct + SDF: median {1e3 * np.median(st['perception_s']):.1f} ms, "
              f"p90 {1e3 * np.percentile(st['perception_s'], 90):.1f} ms (segment {1e3 * np.median(st['segment_s']):.1f}, "
              f"occupancy {1e3 * np.median(st['occupancy_s']):.1f}, EDT SDF {1e3 * np.median(st['sdf_s']):.1f}; "
              f"mesh adds {1e3 * np.median(st['mesh_s']):.1f})")
    allp = np.concatenate([stats[e]["perception_s"] for e in stats])
    print(f"\nall families: perception median {1e3 * np.median(allp):.1f} ms, p90 {1e3 * np.percentile(allp, 90):.1f} ms, "
          f"min {1e3 * allp.min():.1f} ms (the min approximates an uncontended machine)")


if __name__ == "__main__":
    main()
