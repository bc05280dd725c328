"""The replanning rate a session sustains here: per-tick latency and deadline misses at 5 and 10 Hz.

Runs realtime sessions (the world moves while the planner thinks) on scenario problems for each
initializer and rate, and prints per (init, rate): ticks, deadline misses (share), latency per tick
(perception = segment + reconstruct, seeding, optimization, total: mean / p95 / max, wall clock), the
CPU seconds of this process per tick, and the sustained rate 1 / p95 latency. The planner runs in
this one process, torch on `--threads` threads (default 1; 2 is one planner on both cores); the load of the machine (os
load average, printed) inflates wall figures, CPU seconds per tick do not depend on it.

    python benchmarks/bench_session_rate.py --scenarios human-reach,sliding-box --seeds 0,1 \
        --inits linear-batch,fm-2 --rates 5,10 --duration 6
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="human-reach,sliding-box")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--inits", default="linear-batch,fm-2")
    ap.add_argument("--rates", default="5,10")
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--clock", default="realtime")
    ap.add_argument("--threads", type=int, default=1, help="torch threads of the planner")
    args = ap.parse_args()

    import torch

    from fmlog.check import configs_in_collision
    from fmlog.record.session_recorder import NullSessionRecorder
    from fmlog.scene.scenarios import sample_scenario
    from fmlog.session.config import SessionConfig
    from fmlog.session.loop import make_session_initializers, run_session

    torch.set_num_threads(args.threads)
    problems = [sample_scenario(sc, int(s), in_collision=configs_in_collision)
                for sc in args.scenarios.split(",") for s in args.seeds.split(",")]
    print(f"{len(problems)} problems, clock {args.clock}, duration {args.duration} s, {torch.get_num_threads()} torch "
          f"threads, os load average {os.getloadavg()}")
    print("init | Hz | sessions | ticks | deadline misses | perception / seed / optimize mean s | "
          "latency mean / p95 / max s | CPU s per tick | sustained Hz (1 / p95)")
    for init in args.inits.split(","):
        for rate in (float(r) for r in args.rates.split(",")):
            cfg = SessionConfig(init=init, rate_hz=rate, clock=args.clock, duration_s=args.duration)
            inits = make_session_initializers(cfg)
            ticks, misses, cpu0 = [], 0, time.process_time()
            for p in problems:
                r = run_session(p, cfg, NullSessionRecorder(), inits)
                ticks += r.ticks
                misses += r.row.deadline_misses
            cpu = time.process_time() - cpu0
            lat = np.array([t.latency_s for t in ticks])
            per = np.mean([t.perception_s for t in ticks])
            seed = np.mean([t.seed_s for t in ticks])
            opt = np.mean([t.optimize_s for t in ticks])
            p95 = float(np.percentile(lat, 95))
            print(f"{init} | {rate:g} | {len(problems)} | {len(ticks)} | {misses} ({100 * misses / len(ticks):.0f} %) | "
                  f"{per:.3f} / {seed:.3f} / {opt:.3f} | {lat.mean():.3f} / {p95:.3f} / {lat.max():.3f} | "
                  f"{cpu / len(ticks):.3f} | {1 / p95:.2f}", flush=True)


if __name__ == "__main__":
    main()
