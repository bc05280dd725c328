"""Planning run recorded (MCAP + Rerun) vs unrecorded (NullRecorder), side by side.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_plan.py [--problems 10] [--repeats 2] [--init linear-batch]
        [--iters 25] [--writers process,inline] [--breakdown]

Runs every problem `--repeats` times unrecorded and once per recorder writer (`Recorder(writer=)`:
"process", the default of `fmlog plan`, and "inline"), the kinds in a rotating order so each sees the
same machine load; same seeds, so the same planning work. Before timing, one run of each kind warms
the process up: the first recorded run also starts the writer process and the first run imports
open3d, and both are printed apart (that is what a one-shot `fmlog plan` pays, beside its imports).
Prints the median, quartiles, and the overhead of recording: the ratio of medians and the median of
the per-run ratios against the unrecorded run of the same problem and repeat. `--breakdown` also
prints, for the process writer, the median wait in `close()` and the time of the recorder's other calls
in the planner's thread (the rest of the overhead is what the writers take beside it). A figure-printing
script, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.plan.plan import PlanConfig
from fmlog.plan.plan_run import plan_to_dir
from fmlog.render import RenderConfig
from fmlog.scene import sample_problem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--init", default="linear-batch")
    ap.add_argument("--iters", type=int, default=25)
    ap.add_argument("--checkpoints", default=None)
    ap.add_argument("--writers", default="process,inline", help="recorded kinds to time: process, inline")
    ap.add_argument("--device", default="cpu", help="cpu or cuda: the same code times the planner on a GPU")
    ap.add_argument("--breakdown", action="store_true",
                    help="also time, per recorded run, Recorder.close (the wait for the writers) and the "
                         "recorder's other calls in the planner's thread; the rest of the overhead is what the "
                         "writers take from the planner beside it")
    args = ap.parse_args()
    spent = _time_recorder_calls() if args.breakdown else None
    parts: dict[str, list] = {"close": [], "calls": []}
    writers = [w for w in args.writers.split(",") if w]
    config = PlanConfig(init=args.init, iterations=args.iters, checkpoint_dir=args.checkpoints, device=args.device,
                        render=RenderConfig(width=160, height=120))
    kinds = ["unrecorded", *writers]
    walls: dict[str, dict[tuple[int, int], float]] = {k: {} for k in kinds}
    with tempfile.TemporaryDirectory() as tmp:
        def run(problem, kind: str, name: str) -> float:
            if spent is not None:
                spent.clear()
            t0 = time.perf_counter()
            plan_to_dir(problem, config, Path(tmp) / name, record=kind != "unrecorded",
                        writer=kind if kind != "unrecorded" else "inline")
            wall = time.perf_counter() - t0
            if spent is not None and kind == "process" and not name.startswith("warm"):
                parts["close"].append(spent.get("close", 0.0))
                parts["calls"].append(spent.get("calls", 0.0))
            return wall

        warm = sample_problem(1, 499, in_collision=configs_in_collision)
        first = {k: run(warm, k, f"warm-{k}") for k in kinds}
        n = 0
        for i in range(args.problems):
            problem = sample_problem(1 + i % 7, 500 + i, in_collision=configs_in_collision)
            for r in range(args.repeats):
                for j in range(len(kinds)):
                    kind = kinds[(n + j) % len(kinds)]
                    walls[kind][(i, r)] = run(problem, kind, f"p{i}-{r}-{kind}")
                n += 1
    bare = walls["unrecorded"]
    print(f"planning run ({args.init}, {args.iters} iterations, 6 cameras at 160x120, device {args.device}), "
          f"{len(bare)} runs of each kind after one warm-up run each")
    print(f"  {'kind':12s} {'median':>8s} {'p25':>8s} {'p75':>8s} {'overhead (medians)':>19s} {'overhead (paired)':>18s}"
          f" {'first run':>10s}")
    for kind in kinds:
        w = np.array(list(walls[kind].values()))
        line = f"  {kind:12s} {np.median(w):8.3f} {np.percentile(w, 25):8.3f} {np.percentile(w, 75):8.3f}"
        if kind != "unrecorded":
            paired = statistics.median(walls[kind][key] / bare[key] - 1 for key in bare)
            line += f" {100 * (np.median(w) / np.median(list(bare.values())) - 1):+18.1f}% {100 * paired:+17.1f}%"
        else:
            line += " " * 39
        print(line + f" {first[kind]:9.3f}s")
    if spent is not None and parts["close"]:
        print(f"  process writer, median per run: close() waits {1000 * np.median(parts['close']):.1f} ms, the "
              f"recorder's other calls take {1000 * np.median(parts['calls']):.1f} ms in the planner's thread")
    print("  target: recording overhead <= +10 % (`fmlog plan` records with writer=process)")


def _time_recorder_calls() -> dict[str, float]:
    """Wrap Recorder's public methods: the seconds spent in close() and in the other (outermost) calls."""
    import functools

    from fmlog.record.recorder import Recorder

    spent: dict[str, float] = {}
    depth = [0]
    for name, fn in list(vars(Recorder).items()):
        if not callable(fn) or (name.startswith("_") and name != "__init__"):
            continue

        def timed(*a, _fn=fn, _key="close" if name == "close" else "calls", **k):
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    spent[_key] = spent.get(_key, 0.0) + time.perf_counter() - t0

        setattr(Recorder, name, functools.wraps(fn)(timed))
    return spent


if __name__ == "__main__":
    main()
