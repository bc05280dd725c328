"""Per-stage profile of expert dataset generation on a fixed set of problems of every family.

    .venv/bin/python benchmarks/bench_generate.py [--preset paper] [--per-env 3] [--seed 300] [--envs 1..7]

Runs the real per-problem function (`fmlog.batch.expert_problem.generate_one`) in this one
process (one core, torch threads 1) with a real recorder, for problems (env, seed) with seed in
[--seed, --seed + --per-env) of each env, and prints, per stage (sample, expert, smooth, refine,
check, render, segment, record), the mean and median seconds per attempt and the seconds per
*kept* problem (the stage's total over all attempts divided by the kept count). `record` is the
time spent inside the recorder's calls; `total` is the attempt's wall time and `cpu` its CPU time
(this process; load-independent where the machine is shared). A figure-printing script, not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import time
from collections import defaultdict

import torch

from fmlog.check import configs_in_collision
from fmlog.batch.expert_problem import generate_one
from fmlog.cli.generate import parse_envs
from fmlog.batch.presets import generate_preset
from fmlog.record import Recorder
from fmlog.scene import sample_problem

STAGES = ("sample", "expert", "smooth", "refine", "check", "render", "segment", "record")
_TIMED = ("scene", "camera", "points", "mesh", "trajectories", "iterate", "arrays", "metrics", "log", "flush")


class TimedRecorder:
    """A real Recorder whose writing calls are timed (seconds accumulate in `.time_s`)."""

    def __init__(self, rec):
        self._rec = rec
        self.time_s = 0.0

    def __getattr__(self, name):
        attr = getattr(self._rec, name)
        if name not in _TIMED:
            return attr

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return attr(*args, **kwargs)
            finally:
                self.time_s += time.perf_counter() - t0

        return timed


def profile(envs, preset, seed: int, per_env: int, out_dir) -> list[dict]:
    """One row per attempt: env, seed, kept, reason, `<stage>_s` for every stage, total_s."""
    rows = []
    with Recorder(out_dir, name="bench") as real:
        for env in envs:
            for s in range(seed, seed + per_env):
                rec = TimedRecorder(real)
                t0 = time.perf_counter()
                sample_problem(env, s, in_collision=configs_in_collision)  # timed alone; generate_one samples again
                sample_s = time.perf_counter() - t0
                t1, c1 = time.perf_counter(), time.process_time()
                out = generate_one(env, s, preset, rec)
                wall, cpu = time.perf_counter() - t1, time.process_time() - c1
                row = {"env": env, "seed": s, "kept": bool(out["kept"]), "reason": out["reason"],
                       "sample_s": out.get("sample_s", sample_s), "record_s": rec.time_s, "total_s": wall,
                       "cpu_s": cpu}
                for st in STAGES[1:-1]:
                    row[f"{st}_s"] = float(out.get(f"{st}_s", 0.0))
                row["refine_iterations"] = int(out.get("refine_iterations", 0))
                rows.append(row)
                print(f"env {env} seed {s}: {'kept' if row['kept'] else 'discarded (' + row['reason'] + ')'} "
                      f"{wall:.2f} s", file=sys.stderr)
    return rows


def table(rows: list[dict]) -> str:
    kept = sum(r["kept"] for r in rows)
    lines = [f"{len(rows)} attempts, {kept} kept ({100 * kept / max(1, len(rows)):.0f} %)",
             f"{'stage':<8} {'mean/attempt':>13} {'median/attempt':>15} {'per kept':>9}"]
    for st in (*STAGES, "total", "cpu"):
        v = [r[f"{st}_s"] for r in rows]
        lines.append(f"{st:<8} {statistics.fmean(v):13.3f} {statistics.median(v):15.3f} "
                     f"{sum(v) / max(1, kept):9.3f}")
    its = [r["refine_iterations"] for r in rows if r["refine_iterations"]]
    if its:
        lines.append(f"refine iterations per refined attempt: mean {statistics.fmean(its):.1f}")
    by_env = defaultdict(list)
    for r in rows:
        by_env[r["env"]].append(r)
    lines.append(f"{'env':<4} {'kept':>7} {'s/attempt':>10} {'s/kept':>8}  discarded because")
    for env, rs in sorted(by_env.items()):
        k = sum(r["kept"] for r in rs)
        tot = sum(r["total_s"] for r in rs)
        why = ", ".join(sorted({r["reason"].split(":")[0] for r in rs if not r["kept"]}))
        lines.append(f"{env:<4} {k:>3}/{len(rs):<3} {tot / len(rs):10.2f} {tot / max(1, k):8.2f}  {why}")
    return "\n".join(lines)


def override(preset, assignments: list[str]):
    """The preset with FIELD=VALUE (or expert.FIELD=VALUE) replaced; tuples as comma lists."""
    for text in assignments:
        key, value = text.split("=", 1)
        target, name = (preset.expert, key.split(".", 1)[1]) if key.startswith("expert.") else (preset, key)
        old = getattr(target, name)
        if isinstance(old, tuple):
            new = tuple(type(old[0])(v) for v in value.split(","))
        elif isinstance(old, bool):
            new = value.lower() in ("1", "true", "yes")
        else:
            new = type(old)(value)
        target = dataclasses.replace(target, **{name: new})
        preset = dataclasses.replace(preset, expert=target) if key.startswith("expert.") else target
    return preset


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--envs", default="1..7")
    ap.add_argument("--per-env", type=int, default=3)
    ap.add_argument("--seed", type=int, default=300)
    ap.add_argument("--json", default=None, help="also write the per-attempt rows here")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="override a preset field (a lever), e.g. refine_seeds=2, refine_schedule=50, "
                         "expert.max_iterations=800; repeatable")
    args = ap.parse_args()
    torch.set_num_threads(1)
    preset = override(generate_preset(args.preset), args.set)
    with tempfile.TemporaryDirectory() as tmp:
        rows = profile(parse_envs(args.envs), preset, args.seed, args.per_env, tmp)
    print(f"preset {preset.name}, envs {args.envs}, seeds {args.seed}..{args.seed + args.per_env - 1}"
          + (f", set {' '.join(args.set)}" if args.set else ""))
    print(table(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
