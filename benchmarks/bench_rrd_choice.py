"""What `--rrd all|failures|none` costs: the same `fmlog eval` (or `generate`) run with each choice,
alternated, as subprocesses, side by side in one benchmark run.

    .venv/bin/python benchmarks/bench_rrd_choice.py --rounds 3 -- eval --data DATA --limit 1 \\
        --inits linear-batch --iters 0,25 --workers 1

Everything after `--` is the fmlog command line, minus `--rrd`, `--out` and `--no-progress` (added
here; each run writes into a fresh temporary folder). Prints, per choice, the median (and the
minimum: contention on a shared machine only adds) over rounds of the process tree's CPU time (user + sys of the command and its worker processes, Rerun's threads
included; load-independent where the machine is shared) and wall time, the ratio to `all`, the
problems the .rrd holds and its bytes. CPU includes the fixed start-up (imports, model loading),
so the per-problem saving is also printed. A figure-printing script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHOICES = ("all", "none", "failures")


def _cpu_children_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_once(command: list[str], choice: str, out: Path) -> dict:
    """One run: CPU [s] of the process tree, wall [s], problems done, .rrd bytes."""
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    cpu0, t0 = _cpu_children_s(), time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "fmlog", *command, "--rrd", choice, "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, env=env)
    wall, cpu = time.perf_counter() - t0, _cpu_children_s() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"fmlog {' '.join(command)} --rrd {choice} exited {proc.returncode}: {proc.stderr[-2000:]}")
    report = json.loads(proc.stdout[: proc.stdout.rindex("}") + 1])
    problems = report.get("evaluated", report.get("new_problems", 0))
    return {"cpu_s": cpu, "wall_s": wall, "problems": problems,
            "rrd_bytes": sum(p.stat().st_size for p in out.rglob("*.rrd"))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds; each runs every choice once (default 3)")
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- then the fmlog command line")
    args = ap.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        ap.error("give the fmlog command after --, e.g. -- eval --data DATA --limit 1")
    runs: dict[str, list[dict]] = {c: [] for c in CHOICES}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = CHOICES if r % 2 == 0 else tuple(reversed(CHOICES))  # alternate which choice goes first
            for choice in order:
                runs[choice].append(run_once(command, choice, Path(tmp) / f"{choice}-{r}"))
                print(f"round {r} {choice:<8} cpu {runs[choice][-1]['cpu_s']:.2f} s  wall {runs[choice][-1]['wall_s']:.2f} s",
                      file=sys.stderr)
    med = {c: {k: statistics.median(x[k] for x in runs[c]) for k in ("cpu_s", "wall_s", "problems", "rrd_bytes")}
           for c in CHOICES}
    base = med["all"]
    print(f"fmlog {' '.join(command)}  ({args.rounds} rounds, alternated; median)")
    low = {c: min(x["cpu_s"] for x in runs[c]) for c in CHOICES}
    print(f"{'--rrd':<9} {'cpu [s]':>8} {'vs all':>7} {'saved/problem [s]':>18} {'min cpu [s]':>12} {'vs all':>7} "
          f"{'wall [s]':>9} {'vs all':>7} {'.rrd [MB]':>10}")
    for c in CHOICES:
        m = med[c]
        saved = (base["cpu_s"] - m["cpu_s"]) / max(m["problems"], 1)
        print(f"{c:<9} {m['cpu_s']:8.2f} {m['cpu_s'] / base['cpu_s']:7.3f} {saved:18.3f} {low[c]:12.2f} "
              f"{low[c] / low['all']:7.3f} {m['wall_s']:9.2f} {m['wall_s'] / base['wall_s']:7.3f} {m['rrd_bytes'] / 1e6:10.2f}")


if __name__ == "__main__":
    main()
