"""Recorder and reader throughput (prints figures; not a test).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_record.py [--n 1000] [--problems 2000]

Write: 1,000 clouds of 1,024 labelled points and 1,000 trajectories of 128x6 (mcap-only,
rerun-only, both, null). Read: numpy bundles and Polars tables. Extraction: /dataset/expert bundles
((128,6) trajectory, start, goal, 6 clouds (1024,4)) per second from a folder of recordings.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fmlog.record import NullRecorder, Recorder
from fmlog.record.read import iter_bundles, read_arrays, read_table


def _write(d: Path, name: str, n: int, mcap: bool, rerun: bool, null: bool = False) -> float:
    rng = np.random.default_rng(0)
    clouds = rng.random((n, 1024, 3), dtype=np.float32)
    labels = rng.integers(0, 2, (n, 1024))
    trajs = rng.random((n, 1, 128, 6), dtype=np.float32)
    ee = rng.random((n, 1, 128, 3), dtype=np.float32)
    t0 = time.perf_counter()
    with (NullRecorder() if null else Recorder(d, name=name, mcap=mcap, rerun=rerun)) as rec:
        for i in range(n):
            rec.points("/perception/points", clouds[i], labels[i])
            rec.trajectories("/seed/trajectories", trajs[i], ee[i])
    return time.perf_counter() - t0


def _write_dataset(d: Path, problems: int, files: int) -> None:
    rng = np.random.default_rng(1)
    clouds = rng.random((6, 1024, 4), dtype=np.float32)
    for f in range(files):
        with Recorder(d, name=f"gen{f}", rerun=False) as rec:
            for p in range(problems // files):
                pid = f"env1-seed{f * 100000 + p}"
                with rec.set_problem(pid):
                    rec.arrays("/dataset/expert", {"env": 1}, q_rad=rng.random((128, 6), dtype=np.float32),
                               start_rad=np.zeros(6, np.float32), goal_rad=np.ones(6, np.float32),
                               **{f"cloud{k}": clouds[k] for k in range(6)})
                    rec.metrics("generate", {"ok": True, "time_s": 0.1})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--problems", type=int, default=2000)
    args = ap.parse_args()
    n = args.n
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        _write(d / "warmup", "warmup", 20, mcap=True, rerun=True)  # imports, schema classes, FK model
        print(f"write {n} clouds (1024 pts) + {n} trajectories (128x6):")
        for label, kw in [("null", dict(mcap=False, rerun=False, null=True)), ("mcap", dict(mcap=True, rerun=False)),
                          ("rerun", dict(mcap=False, rerun=True)), ("both", dict(mcap=True, rerun=True))]:
            dt = _write(d, label, n, **kw)
            size = sum(p.stat().st_size for p in d.glob(f"{label}.*")) / 1e6
            print(f"  {label:6s} {dt:7.3f} s  {2 * n / dt:9.0f} msg/s  {size:7.1f} MB")
        path = d / "mcap.mcap"
        for topic in ("/perception/points", "/seed/trajectories"):
            t0 = time.perf_counter()
            b = read_arrays(path, topic)
            t1 = time.perf_counter()
            df = read_table(path, topic)
            t2 = time.perf_counter()
            print(f"read {topic}: numpy {len(b) / (t1 - t0):8.0f} msg/s ({t1 - t0:.3f} s), "
                  f"polars {df.height / (t2 - t1):8.0f} rows/s ({t2 - t1:.3f} s)")
        ds = d / "dataset"
        t0 = time.perf_counter()
        _write_dataset(ds, args.problems, files=4)
        tw = time.perf_counter() - t0
        t0 = time.perf_counter()
        count = 0
        for b in iter_bundles(ds, "/dataset/expert"):
            q = b.arrays["q_rad"]
            pts = np.stack([b.arrays[f"cloud{k}"] for k in range(6)])
            count += 1
        te = time.perf_counter() - t0
        assert q.shape == (128, 6) and pts.shape == (6, 1024, 4)
        mb = sum(p.stat().st_size for p in ds.glob("*.mcap")) / 1e6
        print(f"dataset: wrote {args.problems} problems in 4 files ({mb:.0f} MB) at {args.problems / tw:.0f}/s; "
              f"extracted {count} problems at {count / te:.0f} problems/s ({te:.3f} s)")


if __name__ == "__main__":
    main()
