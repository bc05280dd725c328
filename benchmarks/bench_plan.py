"""Planning run recorded (MCAP + Rerun) vs unrecorded (NullRecorder), side by side.

    .venv/bin/python benchmarks/bench_plan.py [--problems 6] [--repeats 2] [--init linear-batch] [--iters 25]

Alternates recorded and unrecorded runs of the same problems (same seeds, so the same work) and
prints per-stage medians and the overhead ratio of recording. A figure-printing script, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from fmlog.check import configs_in_collision
from fmlog.pipeline.plan import PlanConfig
from fmlog.pipeline.plan_run import plan_to_dir
from fmlog.render import RenderConfig
from fmlog.scene import sample_problem


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--problems", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--init", default="linear-batch")
    ap.add_argument("--iters", type=int, default=25)
    ap.add_argument("--checkpoints", default=None)
    ap.add_argument("--device", default="cpu", help="cpu or cuda: the same code times the planner on a GPU")
    args = ap.parse_args()
    config = PlanConfig(init=args.init, iterations=args.iters, checkpoint_dir=args.checkpoints, device=args.device,
                        render=RenderConfig(width=160, height=120))
    walls = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.problems):
            problem = sample_problem(1 + i % 7, 500 + i, in_collision=configs_in_collision)
            for r in range(args.repeats):
                for record in ((True, False) if r % 2 == 0 else (False, True)):
                    t0 = time.perf_counter()
                    plan_to_dir(problem, config, Path(tmp) / f"p{i}-{r}-{record}", record=record)
                    walls[record].append(time.perf_counter() - t0)
    rec, bare = statistics.median(walls[True]), statistics.median(walls[False])
    print(f"planning run ({args.init}, {args.iters} iterations, 6 cameras at 160x120, device {args.device}), "
          f"{len(walls[True])} runs each")
    print(f"  unrecorded median {bare:.3f} s   recorded (MCAP + Rerun) median {rec:.3f} s")
    print(f"  recording overhead: {100 * (rec / bare - 1):+.1f} %  (target <= +10 %)")


if __name__ == "__main__":
    main()
