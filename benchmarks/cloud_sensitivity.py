"""How much the seed networks read the point cloud (issue 23): cloud swap vs noise redraw.

For fresh problems of every family (seeds never in a preset), the single-view cloud is perceived
as `fmlog eval` does (camera 0 at 160 x 120, segmented, 1,024 labelled points); then for the FM
(fm-2) and the Transformer checkpoints, `fmlog.seed.sensitivity.measure` draws seeds with the
problem's own cloud, with another noise draw, and with the cloud of a problem of ANOTHER family.
Prints per family and overall: the seed change under the swap, under the noise redraw (FM), the
seed's distance from linear, the ratios, and the embedding spreads (cloud vs start vs goal).

    OMP_NUM_THREADS=1 python benchmarks/cloud_sensitivity.py [--per-family 20] [--checkpoints ROOT] [--inits fm-2,fm-2-g1,transformer] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def perceive_cases(per_family: int, first_seed: int):
    from fmlog.check import configs_in_collision
    from fmlog.render import RenderConfig, render
    from fmlog.scene.sampler import sample_problem
    from fmlog.segment import SegmentConfig, segment
    from fmlog.seed.sensitivity import SensitivityCase

    cases = []
    for k in range(per_family):
        for env in range(1, 8):  # alternate families: each case's swap partner is another family's scene
            p = sample_problem(env, first_seed + k, in_collision=configs_in_collision)
            r = render(p, RenderConfig(width=160, height=120, num_cameras=1), np.random.default_rng(first_seed + k))
            v = r.views[0]
            seg = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, p.start_rad, SegmentConfig(),
                          np.random.default_rng(first_seed + k))
            cases.append(SensitivityCase(np.asarray(p.start_rad), np.asarray(p.goal_rad), seg.points.astype(np.float32), env))
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-family", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=90000)
    ap.add_argument("--checkpoints", default=None, help="root holding fm/ and transformer/ (default: the shipped ones)")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    ap.add_argument("--inits", default="fm-2,fm-2-g1,transformer",
                    help="initializers to measure (fm-2 samples with the checkpoint's shipped guidance, fm-2-g1 without)")
    args = ap.parse_args(argv)
    import torch

    from fmlog.seed import make_initializer
    from fmlog.seed.sensitivity import SHIP_MIN_SWAP_NOISE_RATIO, measure

    torch.set_num_threads(1)
    cases = perceive_cases(args.per_family, args.first_seed)
    out = {}
    for name in args.inits.split(","):
        sens = measure(make_initializer(name, args.checkpoints), cases)
        out[name] = {"overall": sens.summary(), "per_family": {}}
        for env in range(1, 8):
            m = sens.env == env
            out[name]["per_family"][env] = {"swap_rad": float(sens.swap_rad[m].mean()), "noise_rad": float(sens.noise_rad[m].mean()),
                                            "from_linear_rad": float(sens.from_linear_rad[m].mean())}
    print(f"{len(cases)} problems ({args.per_family} per family, seeds {args.first_seed}+), checkpoints: "
          f"{args.checkpoints or 'shipped'}")
    print("| init | family | cloud swap [rad] | noise redraw [rad] | from linear [rad] | swap/noise | swap/linear |")
    print("|---|---|---|---|---|---|---|")
    for name, r in out.items():
        for env, f in r["per_family"].items():
            ratio = f["swap_rad"] / f["noise_rad"] if f["noise_rad"] > 0 else float("nan")
            print(f"| {name} | env {env} | {f['swap_rad']:.3f} | {f['noise_rad']:.3f} | {f['from_linear_rad']:.3f} | "
                  f"{ratio:.2f} | {f['swap_rad'] / f['from_linear_rad']:.2f} |")
        o = r["overall"]
        print(f"| {name} | all | {o['swap_rad']:.3f} | {o['noise_rad']:.3f} | {o['from_linear_rad']:.3f} | "
              f"{o['swap_noise_ratio']:.2f} | {o['swap_linear_ratio']:.2f} |")
    print("\nembedding spread (per-dimension std over the problems):")
    for name, r in out.items():
        o = r["overall"]
        print(f"  {name}: cloud {o['spread_cloud']:.3f}, start {o['spread_start']:.3f}, goal {o['spread_goal']:.3f}")
    if "fm-2" in out:
        ratio = out["fm-2"]["overall"]["swap_noise_ratio"]
        print(f"\nFM (fm-2, as shipped) swap/noise ratio {ratio:.2f} (ship gate: >= {SHIP_MIN_SWAP_NOISE_RATIO})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
