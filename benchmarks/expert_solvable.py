"""Which of a bench_feasibility run's problems the expert can solve: the denominator a success rate needs.

    .venv/bin/python benchmarks/expert_solvable.py RESULTS.jsonl [RESULTS2.jsonl ...] [--preset paper] \
        [--field true] [--budget 100] [--out solvable.json]

`fmlog generate` keeps a problem only when its expert (RRT-Connect, smoothing, refinement on the true
obstacles, the checker) finds a feasible trajectory; `bench_feasibility.py` samples problems with
`sample_problem` and no such filter, so some of its problems may have no solution at all. For every
problem that no initializer solved at `--budget` on `--field`, this runs the generate preset's expert
(`fmlog.batch.expert_problem.solve_expert`, the same seed) and says whether it finds one; then success per
family and overall against both denominators (all problems, expert-solvable ones) with Wilson intervals.
A figure-printing script, not a test.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+")
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--field", default="true")
    ap.add_argument("--budget", type=int, default=100)
    ap.add_argument("--out", default=None, help="JSON of the expert's verdict per unsolved problem (resumes from it)")
    args = ap.parse_args()

    from scipy.stats import binomtest

    from fmlog.batch.expert_problem import solve_expert
    from fmlog.batch.presets import generate_preset
    from fmlog.check import configs_in_collision
    from fmlog.record import NullRecorder
    from fmlog.scene import sample_problem
    from fmlog.scene.families import FAMILY_NAMES

    solved = defaultdict(bool)  # (env, seed, init) -> any seed checker-feasible
    for path in args.results:
        for line in Path(path).read_text().splitlines():
            r = json.loads(line)
            if r["field"] == args.field and r["budget"] == args.budget:
                solved[(r["env"], r["seed"], r["init"])] |= r["truth"]
    problems = sorted({(e, s) for e, s, _ in solved})
    inits = sorted({i for _, _, i in solved})
    unsolved = [p for p in problems if not any(solved[(*p, i)] for i in inits)]
    out = Path(args.out) if args.out else None
    verdicts = json.loads(out.read_text()) if out and out.exists() else {}
    preset = generate_preset(args.preset)
    t0 = time.perf_counter()
    for env, seed in unsolved:
        key = f"{env}:{seed}"
        if key in verdicts:
            continue
        problem = sample_problem(env, seed, in_collision=configs_in_collision)
        traj, reason, _ = solve_expert(problem, preset, NullRecorder())
        verdicts[key] = reason or "solved"
        print(f"env {env} seed {seed}: expert {verdicts[key]}", flush=True)
        if out:
            out.write_text(json.dumps(verdicts, indent=1))
    print(f"{len(unsolved)} of {len(problems)} problems unsolved by every initializer at {args.budget} it. on the "
          f"{args.field} field; the expert ({args.preset} preset) solves "
          f"{sum(verdicts[f'{e}:{s}'] == 'solved' for e, s in unsolved)} of them ({time.perf_counter() - t0:.0f} s)")
    hopeless = {p for p in unsolved if verdicts[f"{p[0]}:{p[1]}"] != "solved"}

    def cell(k, n):
        if n == 0:
            return "-"
        ci = binomtest(k, n).proportion_ci(method="wilson")
        return f"{100 * k / n:5.1f} % [{100 * ci.low:4.1f}, {100 * ci.high:5.1f}] (n={n})"

    print(f"success at {args.budget} it. on the {args.field} field: all problems | expert-solvable problems")
    for init in inits:
        for env in sorted({e for e, _ in problems}) + [None]:
            ps = [p for p in problems if env is None or p[0] == env]
            ok = [p for p in ps if solved[(*p, init)]]
            sol = [p for p in ps if p not in hopeless]
            name = "overall" if env is None else str(FAMILY_NAMES[env])
            print(f"  {init:18s} {name:9s} {cell(len(ok), len(ps)):32s} | {cell(len(ok), len(sol))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
