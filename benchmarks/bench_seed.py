"""Inference time of the seed initializers: FM-1 / FM-2 (10 seeds) beside the Transformer.

Randomly initialized weights (timing does not depend on training; AdaLN and heads are perturbed
away from their zero init so no branch is trivially zero). The full `sample` path is timed:
cloud subsampling, condition encoding (PointNet++), the network passes, denormalize, clip.

    .venv/bin/python benchmarks/bench_seed.py --preset cpu --threads 2
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np
import torch

from fmlog.seed import SeedCondition, make_initializer
from fmlog.seed.checkpoint import build_network, save_checkpoint
from fmlog.seed.config import model_preset
from fmlog.seed.normalizer import JointNormalizer


def random_checkpoints(preset: str, root: str) -> dict[str, int]:
    params = {}
    for kind in ("fm", "transformer"):
        torch.manual_seed(0)
        net = build_network(kind, model_preset(preset))
        with torch.no_grad():
            for p in net.parameters():
                p.add_(0.02 * torch.randn_like(p))
        params[kind] = sum(p.numel() for p in net.parameters())
        save_checkpoint(f"{root}/{kind}", net, JointNormalizer(torch.zeros(6), torch.ones(6)),
                        train_config={"preset": preset}, epoch=0, history=[])
    return params


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.8, 0.8, (1024, 3)), rng.integers(0, 2, 1024)]).astype(np.float32)
    cond = SeedCondition(rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), pts)
    with tempfile.TemporaryDirectory() as root:
        params = random_checkpoints(args.preset, root)
        print(f"preset={args.preset} threads={args.threads} seeds={args.seeds} device={args.device} "
              f"torch={torch.__version__} (random weights)")
        print(f"params: fm={params['fm']:,} transformer={params['transformer']:,}")
        times, mins = {}, {}
        for name in ("transformer-batch", "fm-1", "fm-2", "linear-batch"):
            init = make_initializer(name, root, device=args.device)
            gen = torch.Generator().manual_seed(0)
            for _ in range(3):
                init.sample(cond, args.seeds, gen)  # warm-up
            ts = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                init.sample(cond, args.seeds, gen)
                ts.append(time.perf_counter() - t0)
            times[name] = statistics.median(ts)
            mins[name] = min(ts)
            print(f"{name:18s} median {1e3 * times[name]:8.2f} ms   min {1e3 * min(ts):8.2f} ms")
        init = make_initializer("fm-1", root, device=args.device)
        gen = torch.Generator().manual_seed(0)
        ts = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            init.sample(cond, 1, gen)
            ts.append(time.perf_counter() - t0)
        print(f"{'fm-1 (1 seed)':18s} median {1e3 * statistics.median(ts):8.2f} ms   min {1e3 * min(ts):8.2f} ms"
              "   <- per-sequence cost beside the Transformer's single pass")
        tf = times["transformer-batch"]
        for name in ("fm-1", "fm-2"):
            print(f"{name} / transformer-batch = {times[name] / tf:.2f} (median), {mins[name] / mins['transformer-batch']:.2f}"
                  " (min; robust on a shared machine)   paper target for fm-1: <= 0.90")


if __name__ == "__main__":
    main()
