"""`fmlog dataset DIR --out FILE.parquet`: one row per problem and camera."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("folder", metavar="DATA", help="dataset folder written by `fmlog generate`")
    p.add_argument("--out", required=True, help="Parquet file to write (an existing file is replaced once the new one is whole)")
    p.add_argument("--workers", type=int, default=1, help="reader processes (2 reads a large folder ~2x faster on 2 cores)")


def run(args) -> int:
    from fmlog.batch.dataset import content_hash, load_dataset, to_frame, write_frame
    from fmlog.cli.out_paths import check_out_file
    from fmlog.errors import RecordingError
    from fmlog.outputs import replacing, shown

    check_out_file(args.out, suffixes=(".parquet",))
    if args.workers < 1:
        from fmlog.errors import ConfigError

        raise ConfigError(f"--workers {args.workers}: need >= 1")
    ds = load_dataset(args.folder, workers=args.workers)
    t0 = time.perf_counter()
    frame = to_frame(ds)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with replacing(out) as tmp:  # whole or not at all: a full disk leaves the old file (if any), no temporary one
        try:
            write_frame(frame, tmp)
        except OSError:
            raise
        except Exception as err:  # noqa: BLE001 - Polars reports an I/O failure as its own ComputeError
            if "IO error" not in str(err):
                raise
            raise RecordingError(f"--out {shown(out)}: cannot write ({shown(str(err).splitlines()[0])})") from None
    counts = {s: int((ds.split == s).sum()) for s in sorted(set(ds.split))}
    json.dump({"problems": len(ds), "content_hash": content_hash(ds), "rows": frame.height, "splits": counts, "read_s": round(ds.read_time_s, 3),
               "problems_per_s": round(len(ds) / max(ds.read_time_s, 1e-9), 1),
               "write_s": round(time.perf_counter() - t0, 3), "out": str(out)}, sys.stdout, indent=2)
    print()
    return 0
