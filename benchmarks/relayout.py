"""Rewrite a folder of recordings with this checkout's MCAP writer (`McapStream`): the same messages,
log times, problems and metadata records, in the layout this checkout writes. Two checkouts' layouts
of one folder can then be timed side by side (`benchmarks/bench_extract.py`):

    PYTHONPATH=<old checkout> python benchmarks/relayout.py SRC OLD_DIR
    PYTHONPATH=<new checkout> python benchmarks/relayout.py SRC NEW_DIR

SRC is read with mcap's own reader; its problems come from the channel metadata (one channel per
topic and problem) or from the `fmlog.problems` windows (one channel per topic).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("out")
    args = ap.parse_args()
    from mcap.reader import make_reader

    from fmlog.record.mcap_stream import McapStream

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=False)
    for extra in Path(args.src).glob("*.json"):
        shutil.copy(extra, out / extra.name)
    for path in sorted(Path(args.src).glob("*.mcap")):
        with open(path, "rb") as f:
            reader = make_reader(f)
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            windows = json.loads(metadata.get("fmlog.problems", {}).get("windows", "[]"))
            run = json.loads(metadata["fmlog"]["run"]) if metadata["fmlog"]["run"].startswith('"') else metadata["fmlog"]["run"]
            stream = McapStream(out / path.name, run)
            for name, values in metadata.items():
                if name not in ("fmlog.problems", "fmlog.salvage"):
                    stream.metadata(name, values)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic == "/problem":
                    continue
                pid = channel.metadata.get("problem_id")
                if pid is None:
                    pid = next((p for p, a, b in windows if a <= message.log_time <= b), "")
                stream.write(channel.topic, schema.name, message.data, message.log_time, pid)
            stream.close()
        print(f"{path.name}: {stream.num_messages} messages -> {out / path.name}")


if __name__ == "__main__":
    main()
