#!/usr/bin/env python
"""Does classifier-free guidance make FM seeds read the cloud better? The pillar task of
tests/seed/test_cloud_geometry.py (the right detour is only in the cloud), with clutter boxes,
a tiny FM trained with cloud dropout, then the free-side share of held-out seeds at guidance
weights 1, 2, 3 (and with a zero cloud). Prints one table; every number is measured here.

    OMP_NUM_THREADS=1 python benchmarks/pillar_guidance.py --steps 600 --clutter 4 --test 96 [--encoder v1] [--seed 1]

Held-out problems are drawn with another seed than the training ones; the share counts seeds (10
per problem, the same noise draws for every weight), with a Wilson 95 % interval over problems'
majority sides beside it.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.seed.synthetic: the pillar task

import fmlog.seed.config as model_config  # noqa: E402
from fmlog.seed import SeedCondition, make_initializer  # noqa: E402
from fmlog.seed.train import TrainConfig, train  # noqa: E402
from tests.seed.synthetic import BUMP_RAD, pillar_set  # noqa: E402


def free_side(init, data, sides, seed: int) -> tuple[float, np.ndarray]:
    """(share of seeds on the free side, per-problem majority correct (m,) bool)."""
    gen = torch.Generator().manual_seed(seed)
    bump, s = torch.tensor(BUMP_RAD, dtype=torch.float32), torch.linspace(0, 1, 128)[:, None]
    seeds_ok, majority = [], []
    for i in range(len(data)):
        q = init.sample(SeedCondition(data.start_rad[i], data.goal_rad[i], data.clouds[i, 0]), 10, gen).trajectories_rad
        line = (1 - s) * data.start_rad[i] + s * data.goal_rad[i]
        ok = (torch.sign(((q - line) * bump).sum(-1).mean(-1)) == -float(sides[i])).numpy()
        seeds_ok.append(ok)
        majority.append(ok.mean() > 0.5)
    return float(np.concatenate(seeds_ok).mean()), np.array(majority)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=600, help="optimizer steps (batch 32)")
    ap.add_argument("--train", type=int, default=256, help="training problems")
    ap.add_argument("--test", type=int, default=96, help="held-out problems")
    ap.add_argument("--clutter", type=int, default=4, help="clutter boxes per cloud")
    ap.add_argument("--cloud-dropout", type=float, default=0.15)
    ap.add_argument("--encoder", default="v2", choices=("v1", "v2"))
    ap.add_argument("--weights", default="1,2,3", help="guidance weights to sample with")
    ap.add_argument("--seed", type=int, default=0, help="training seed (initial weights, batches, dropout)")
    args = ap.parse_args()
    from scipy.stats import binomtest

    torch.set_num_threads(1)
    model_config.MODEL_PRESETS["pillar"] = dataclasses.replace(model_config.MODEL_PRESETS["tiny"], preset="pillar")
    train_set, _ = pillar_set(args.train, seed=1, clutter=args.clutter)
    epochs = max(1, round(args.steps * 32 / args.train))
    cfg = TrainConfig(preset="pillar", epochs=epochs, batch_size=32, lr=3e-3, warmup_epochs=2, weight_decay=0.0,
                      progress=False, representation="bspline", residual=True, encoder=args.encoder,
                      sa_norm="none" if args.encoder == "v2" else None, cloud_dropout=args.cloud_dropout, seed=args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fm"
        train("fm", train_set, {}, cfg, out)
        test_set, sides = pillar_set(args.test, seed=2, clutter=args.clutter)
        rows = []
        for w in [float(x) for x in args.weights.split(",")]:
            name = "fm-2" if w == 1.0 else f"fm-2-g{w:g}"
            share, maj = free_side(make_initializer(name, out), test_set, sides, 0)
            ci = binomtest(int(maj.sum()), len(maj)).proportion_ci(method="wilson")
            rows.append((name, share, maj, ci))
        test_set.clouds.zero_()
        zero, _ = free_side(make_initializer("fm-2", out), test_set, sides, 0)
    print(f"pillar task: {args.train} training problems, {args.clutter} clutter boxes, encoder {args.encoder}, "
          f"cloud dropout {args.cloud_dropout}, training seed {args.seed}, {epochs} epochs ({epochs * args.train // 32} steps); {args.test} held-out "
          f"problems x 10 seeds")
    print("| sampler | seeds on the free side | problems (majority) [95 % CI] |")
    print("|---|---|---|")
    for name, share, maj, ci in rows:
        print(f"| {name} | {100 * share:.1f} % | {100 * maj.mean():.1f} % [{100 * ci.low:.1f}, {100 * ci.high:.1f}] |")
    print(f"| fm-2, zero cloud | {100 * zero:.1f} % | (chance: 50 %) |")
    base = rows[0][2]
    for name, _, maj, _ in rows[1:]:
        b, c = int((base & ~maj).sum()), int((~base & maj).sum())
        p = binomtest(min(b, c), b + c).pvalue if b + c else 1.0
        print(f"paired (exact McNemar) {rows[0][0]} vs {name}: {b} problems lost, {c} won, p = {p:.3g}")


if __name__ == "__main__":
    main()
