"""The local backend of `run_sharded`: one spawned process per shard, each running the worker loop
of `fmlog.batch.worker` over its round-robin share of the items. A worker stops between items when
its driver has died, leaving a salvageable shard.
"""

from __future__ import annotations

import os
from typing import Callable

from fmlog.batch.worker import ShardWorker, deal
from fmlog.errors import FmlogError


def _worker(work, setup, items, out_dir: str, shards: list[str], k: int, metadata: dict, rrd: str, queue) -> None:
    parent = os.getppid()
    worker = None
    try:
        worker = ShardWorker(work, setup, out_dir, shards, k, metadata, rrd)
        for item in items:
            if os.getppid() != parent:  # the driver died: stop, leaving a salvageable shard
                break
            queue.put(worker.process(item))
    finally:
        if worker is not None:
            worker.close()
        queue.put(None)


def run_local(items: list, work: Callable, out_dir, shards: list[str], metadata: dict, setup: Callable | None,
              bar, desc: str, rrd: str = "all") -> list[dict]:
    """Process `items` on one spawned process per shard name; returns the summaries in arrival order."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    n = len(shards)
    queue = ctx.Queue()
    procs = [ctx.Process(target=_worker, daemon=True,
                         args=(work, setup, share, str(out_dir), shards, k, metadata, rrd, queue))
             for k, share in enumerate(deal(items, n))]
    for p in procs:
        p.start()
    summaries, finished = [], 0
    while finished < n:
        msg = queue.get()
        if msg is None:
            finished += 1
            continue
        summaries.append(msg)
        bar.record(msg)
    for p in procs:
        p.join()
        if p.exitcode not in (0, None):
            raise FmlogError(f"{desc}: a worker exited with code {p.exitcode}; run the same command again to resume")
    return summaries
