"""What a generated dataset folder cost: kept share, per-stage seconds, size on disk, per env.

    .venv/bin/python benchmarks/dataset_stats.py /work/data/paper

Reads the per-problem timings every `/dataset/expert` and `/dataset/failure` bundle carries
(sample, expert, smooth, refine, check, render, segment; total = the attempt's wall time in its
worker) and prints means per attempt and per kept problem, the kept share per env and the discard
reasons. Works on a folder that is still being written (unfinished shards are read as salvaged).
"""

from __future__ import annotations

import argparse
import statistics
import warnings
from collections import Counter, defaultdict
from pathlib import Path

from fmlog.record import topics as tp
from fmlog.record.read import iter_bundles, mcap_paths

STAGES = ("sample", "expert", "smooth", "refine", "check", "render", "segment", "total")


def rows(folder) -> list[dict]:
    """One dict per finished attempt (first occurrence of each problem id): its attrs + kept."""
    out, seen = [], set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for topic, kept in ((tp.DATASET_EXPERT, True), (tp.DATASET_FAILURE, False)):
            for b in iter_bundles(mcap_paths(folder), topic):
                if b.attrs["problem_id"] in seen:
                    continue
                seen.add(b.attrs["problem_id"])
                out.append({**{k: v for k, v in b.attrs.items() if k != "problem"}, "kept": kept})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    args = ap.parse_args()
    rs = rows(args.folder)
    kept = sum(r["kept"] for r in rs)
    size = sum(p.stat().st_size for p in Path(args.folder).iterdir() if p.is_file())
    print(f"{args.folder}: {len(rs)} attempts, {kept} kept ({100 * kept / max(1, len(rs)):.1f} %), "
          f"{size / 1e9:.2f} GB on disk ({size / max(1, kept) / 1e6:.2f} MB per kept problem)")
    print(f"{'stage':<8} {'mean/attempt':>13} {'median/attempt':>15} {'per kept':>9}")
    for st in STAGES:
        v = [float(r.get(f"{st}_s", 0.0)) for r in rs]
        print(f"{st:<8} {statistics.fmean(v):13.3f} {statistics.median(v):15.3f} {sum(v) / max(1, kept):9.3f}")
    by_env = defaultdict(list)
    for r in rs:
        by_env[int(r["env"])].append(r)
    print(f"{'env':<4} {'kept':>9} {'share':>6}  discarded because")
    for env, er in sorted(by_env.items()):
        k = sum(r["kept"] for r in er)
        why = Counter(r["reason"].split(":")[0] for r in er if not r["kept"])
        print(f"{env:<4} {k:>4}/{len(er):<4} {100 * k / len(er):5.1f} %  {dict(why)}")


if __name__ == "__main__":
    main()
