"""Extraction throughput: a dataset folder of recordings -> the training arrays -> Parquet (`fmlog dataset`).

Prints, per repeat, the problems read, the read's wall time and its CPU time over every process
(the reader processes included), problems/s by each, the Parquet write (one row per problem and
camera, `fmlog.batch.dataset.write_frame`: lz4, row groups of 2,048 rows) and the rate from
folder to finished Parquet file. On a loaded machine the CPU figure is the one that says what the
code costs; on an idle one wall ≈ CPU / workers for a folder of many shards.

    python benchmarks/bench_extract.py recordings/paper --workers 2 --repeats 3 [--no-write]

Run it from another checkout with PYTHONPATH=<checkout> to compare revisions side by side.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path


def _cpu_s() -> float:
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-write", action="store_true", help="time the read only")
    args = ap.parse_args()
    import fmlog
    from fmlog.batch.dataset import load_dataset, to_frame, write_frame

    print(f"fmlog from {Path(fmlog.__file__).parent}; folder {args.folder}; workers {args.workers}")
    for rep in range(args.repeats):
        c0, w0 = _cpu_s(), time.perf_counter()
        ds = load_dataset(args.folder, workers=args.workers)
        c1, w1 = _cpu_s(), time.perf_counter()
        n = len(ds)
        line = (f"rep {rep}: {n} problems  read wall {w1 - w0:.2f} s ({n / (w1 - w0):.0f}/s)  "
                f"read CPU {c1 - c0:.2f} s ({n / (c1 - c0):.0f}/s)")
        if not args.no_write:
            with tempfile.TemporaryDirectory() as d:
                write_frame(to_frame(ds), Path(d) / "x.parquet")
                w2 = time.perf_counter()
                line += (f"  frame + Parquet write wall {w2 - w1:.2f} s CPU {_cpu_s() - c1:.2f} s"
                         f"  folder to Parquet {w2 - w0:.2f} s ({n / (w2 - w0):.0f}/s)")
        print(line, flush=True)
        del ds


if __name__ == "__main__":
    main()
