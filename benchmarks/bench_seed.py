"""Inference time of the seed initializers: FM-1 / FM-2 (10 seeds) of each representation option
beside the Transformer-batch, measured side by side in one run.

Randomly initialized weights (timing does not depend on training; AdaLN and heads are perturbed
away from their zero init so no branch is trivially zero). The full `sample` path is timed:
cloud subsampling, condition encoding (PointNet++), the network passes, decoding, smoothing,
anchoring, clip. Repeats are interleaved (one call of every variant per round), so load changes on
a shared machine hit all variants alike; the ratios to Transformer-batch are the figures to quote.

    .venv/bin/python benchmarks/bench_seed.py --preset cpu --threads 1
    .venv/bin/python benchmarks/bench_seed.py --preset cpu --threads 1 --variants waypoints,bspline,bspline+xattn
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time

import numpy as np
import torch

from fmlog.seed import SeedCondition, make_initializer
from fmlog.seed.checkpoint import build_network, save_checkpoint
from fmlog.seed.config import model_preset
from fmlog.seed.normalizer import JointNormalizer

# variant name -> ModelConfig changes of the FM net ("+" joins options)
OPTIONS = {"waypoints": {}, "bspline": {"representation": "bspline"}, "residual": {"residual": True},
           "xattn": {"cross_attention": True}, "1024": {"num_points": 1024}, "L1": {"num_layers": 1},
           "c96": {"latent_dim": 96}}


def variant_config(preset: str, variant: str):
    changes = {}
    for part in variant.split("+"):
        if part not in OPTIONS:
            raise SystemExit(f"--variants: unknown option {part!r}; known {sorted(OPTIONS)} joined by '+'")
        changes.update(OPTIONS[part])
    return dataclasses.replace(model_preset(preset), **changes)


def random_checkpoint(kind: str, cfg, path: str) -> int:
    torch.manual_seed(0)
    net = build_network(kind, cfg)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.02 * torch.randn_like(p))
    save_checkpoint(path, net, JointNormalizer(torch.zeros(6), torch.ones(6)), train_config={"preset": cfg.preset},
                    epoch=0, history=[])
    return sum(p.numel() for p in net.parameters())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--variants", default="waypoints,bspline,bspline+residual,waypoints+xattn,bspline+xattn,bspline+xattn+1024",
                    help="FM variants, comma list of options joined by '+' (waypoints, bspline, residual, xattn, 1024, "
                         "L1: one SE block, c96: latent 96)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.8, 0.8, (1024, 3)), rng.integers(0, 2, 1024)]).astype(np.float32)
    cond = SeedCondition(rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), pts)
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    with tempfile.TemporaryDirectory() as root:
        inits, params = {}, {}
        params["transformer"] = random_checkpoint("transformer", model_preset(args.preset), f"{root}/tf/transformer")
        inits["transformer-batch"] = make_initializer("transformer-batch", f"{root}/tf", device=args.device)
        for v in variants:
            params[v] = random_checkpoint("fm", variant_config(args.preset, v), f"{root}/{v}/fm")
            for k in (1, 2):
                inits[f"fm-{k} {v}"] = make_initializer(f"fm-{k}", f"{root}/{v}", device=args.device)
        inits["linear-batch"] = make_initializer("linear-batch")
        print(f"preset={args.preset} threads={args.threads} seeds={args.seeds} device={args.device} "
              f"torch={torch.__version__} (random weights, {args.repeats} interleaved rounds)")
        print("params: " + ", ".join(f"{k}={n:,}" for k, n in params.items()))
        gen = torch.Generator().manual_seed(0)
        ts: dict[str, list[float]] = {name: [] for name in inits}
        for r in range(args.repeats + 3):
            for name, init in inits.items():
                t0 = time.perf_counter()
                init.sample(cond, args.seeds, gen)
                if r >= 3:  # the first rounds warm up
                    ts[name].append(time.perf_counter() - t0)
        tf_med, tf_min = statistics.median(ts["transformer-batch"]), min(ts["transformer-batch"])
        for name, t in ts.items():
            med, lo = statistics.median(t), min(t)
            print(f"{name:28s} median {1e3 * med:8.2f} ms  min {1e3 * lo:8.2f} ms   / transformer-batch: "
                  f"{med / tf_med:5.2f} (median) {lo / tf_min:5.2f} (min)")
        print("paper-derived target for fm-1: <= 0.90 x transformer-batch")


if __name__ == "__main__":
    main()
