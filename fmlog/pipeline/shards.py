"""Run work items in worker processes (or Ray actors: `fmlog.pipeline.ray_backend`), each writing its
own recording shard.

A shard is `<prefix>-<stamp>-w<k>.mcap/.rrd` in `out_dir`. A worker stops between items when its
driver has died, leaving a salvageable shard. `work(item, rec, state)` returns a flat summary dict
that reaches the driver's progress bar; `setup()` builds per-worker state once (e.g. loaded models).
"""

from __future__ import annotations

import os
import time
import uuid
from typing import Callable

from fmlog.errors import ConfigError, FmlogError


MAX_PROBLEMS_PER_SHARD = 1000
"""Items per shard file. MCAP channel ids are 16-bit and every (topic, problem) has its own channel
(a generate problem ~33 channels, an eval problem ~19), so one file holds at most ~2,000 generate
problems: a worker moves on to a new file (`<shard>-1`, `<shard>-2`, ...) after this many items."""


def part_name(shard: str, part: int) -> str:
    """The file name of part `part` of a worker's shard: `<shard>`, then `<shard>-1`, `<shard>-2`, ..."""
    return shard if part == 0 else f"{shard}-{part}"


def shard_recorder(out_dir, shards: list[str], k: int, metadata: dict, part: int = 0, rrd: str = "all"):
    """The Recorder of shard k (file `part` of it): the shards of one run share one Rerun recording
    (their folder opens as one view), and worker k numbers its problems k+1, k+1+n, ... (items are
    dealt out round-robin), so the `problem` timeline follows the run's item order. rrd: which problems
    its .rrd holds (`Recorder`)."""
    from fmlog.record import Recorder

    rec = Recorder(out_dir, name=part_name(shards[k], part), metadata=metadata, rerun_recording=shards[k].rsplit("-w", 1)[0], rrd=rrd)
    rec.number_problems(k + 1 + part * MAX_PROBLEMS_PER_SHARD * len(shards), len(shards))
    return rec


class ShardFiles:
    """The recorder for each next item of one worker, starting a new file every MAX_PROBLEMS_PER_SHARD
    items; `make(part)` opens file `part` (a Recorder)."""

    def __init__(self, make: Callable):
        self.make, self.rec, self.items, self.part = make, None, 0, 0

    def next(self):
        if self.rec is not None and self.items == MAX_PROBLEMS_PER_SHARD:
            self.rec.close()
            self.rec, self.items, self.part = None, 0, self.part + 1
        if self.rec is None:
            self.rec = self.make(self.part)
        self.items += 1
        return self.rec

    def close(self) -> None:
        if self.rec is not None:
            self.rec.close()
            self.rec = None


def _worker(work, setup, items, out_dir: str, shards: list[str], k: int, metadata: dict, rrd: str, queue) -> None:
    import torch

    torch.set_num_threads(1)
    parent = os.getppid()
    files = ShardFiles(lambda part: shard_recorder(out_dir, shards, k, metadata, part, rrd))
    try:
        state = setup() if setup is not None else None
        for item in items:
            if os.getppid() != parent:  # the driver died: stop, leaving a salvageable shard
                break
            queue.put(work(item, files.next(), state))
    finally:
        files.close()
        queue.put(None)


BACKENDS = ("local", "ray")


def run_sharded(items: list, work: Callable, out_dir, prefix: str, metadata: dict, workers: int = 1,
                setup: Callable | None = None, progress: bool = True, desc: str = "", backend: str = "local",
                address: str | None = None, rrd: str = "all",
                summarize: Callable[[list[dict]], str] | None = None) -> list[dict]:
    """Process `items` over `workers` processes (spawned; backend "local") or Ray actors (backend
    "ray", on the cluster at `address`, or a local instance of `workers` CPUs when None); returns
    the summaries in arrival order. rrd: "all" | "failures" | "none", which problems the shards' .rrd
    files hold (`work` ends each problem with `rec.end_problem(failed=...)`). summarize(summaries so
    far) -> a short text shown live beside the progress bar (e.g. success per initializer)."""
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r}: allowed {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ConfigError(f"--address {address!r} needs --backend ray")
    if not items:
        return []
    stamp = time.strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:6]
    n = max(1, min(workers, len(items)))
    shards = [f"{prefix}-{stamp}-w{k}" for k in range(n)]
    with ProgressBar(summarize, total=len(items), desc=desc, disable=not progress, unit="problem") as bar:
        if backend == "ray":
            from fmlog.pipeline.ray_backend import run_ray

            return run_ray(items, work, out_dir, shards, metadata, setup, bar, address, rrd)
        return _run_local(items, work, out_dir, shards, metadata, setup, bar, desc or prefix, rrd)


class ProgressBar:
    """A tqdm bar that also shows `summarize(summaries so far)` beside it, updated with every summary."""

    def __init__(self, summarize: Callable[[list[dict]], str] | None, **tqdm_kwargs):
        from tqdm import tqdm

        self._bar = tqdm(**tqdm_kwargs)
        self._summarize, self._seen = summarize, []

    def record(self, summary: dict) -> None:
        self._seen.append(summary)
        if self._summarize is not None:
            self._bar.set_postfix_str(self._summarize(self._seen), refresh=False)
        self._bar.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._bar.close()
        return False


def _run_local(items, work, out_dir, shards, metadata, setup, bar, desc: str, rrd: str) -> list[dict]:
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    n = len(shards)
    queue = ctx.Queue()
    procs = [ctx.Process(target=_worker, daemon=True,
                         args=(work, setup, items[k::n], str(out_dir), shards, k, metadata, rrd, queue))
             for k in range(n)]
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
