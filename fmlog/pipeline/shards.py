"""Run work items in worker processes, each writing its own recording shard.

A shard is `<prefix>-<stamp>-w<k>.mcap/.rrd` in `out_dir`. A worker stops between items when its
driver has died, leaving a salvageable shard. `work(item, rec, state)` returns a flat summary dict
that reaches the driver's progress bar; `setup()` builds per-worker state once (e.g. loaded models).
"""

from __future__ import annotations

import os
import time
import uuid
from typing import Callable

from fmlog.errors import FmlogError


def _worker(work, setup, items, out_dir: str, shard: str, metadata: dict, queue) -> None:
    import torch

    from fmlog.record import Recorder

    torch.set_num_threads(1)
    parent = os.getppid()
    try:
        state = setup() if setup is not None else None
        with Recorder(out_dir, name=shard, metadata=metadata) as rec:
            for item in items:
                if os.getppid() != parent:  # the driver died: stop, leaving a salvageable shard
                    break
                queue.put(work(item, rec, state))
    finally:
        queue.put(None)


def run_sharded(items: list, work: Callable, out_dir, prefix: str, metadata: dict, workers: int = 1,
                setup: Callable | None = None, progress: bool = True, desc: str = "") -> list[dict]:
    """Process `items` over `workers` processes (spawned); returns the summaries in arrival order."""
    import multiprocessing as mp

    from tqdm import tqdm

    if not items:
        return []
    ctx = mp.get_context("spawn")
    stamp = time.strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:6]
    n = max(1, min(workers, len(items)))
    queue = ctx.Queue()
    procs = [ctx.Process(target=_worker, daemon=True,
                         args=(work, setup, items[k::n], str(out_dir), f"{prefix}-{stamp}-w{k}", metadata, queue))
             for k in range(n)]
    for p in procs:
        p.start()
    summaries, finished = [], 0
    with tqdm(total=len(items), desc=desc, disable=not progress, unit="problem") as bar:
        while finished < n:
            msg = queue.get()
            if msg is None:
                finished += 1
                continue
            summaries.append(msg)
            bar.update(1)
    for p in procs:
        p.join()
        if p.exitcode not in (0, None):
            raise FmlogError(f"{desc or prefix}: a worker exited with code {p.exitcode}; run the same command "
                             "again to resume")
    return summaries
