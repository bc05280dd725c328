"""Run work items over W workers, each writing its own recording shard: `run_sharded`.

A shard is `<prefix>-<stamp>-w<k>.mcap/.rrd` in `out_dir`; the worker loop is
`fmlog.batch.worker.ShardWorker`, run in spawned processes (`backends.local`) or Ray actors
(`backends.ray`). `work(item, rec, state)` returns a flat summary dict that reaches the driver's
progress bar; `setup()` builds per-worker state once (e.g. loaded models).
"""

from __future__ import annotations

import time
import uuid
from typing import Callable

from fmlog.errors import ConfigError

BACKENDS = ("local", "ray")


def check_backend(backend: str, address: str | None) -> None:
    """The one rule of where a batch runs: backend in BACKENDS; an `address` only with backend "ray"."""
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r}: allowed {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ConfigError(f"--address {address!r} needs --backend ray")


def run_sharded(items: list, work: Callable, out_dir, prefix: str, metadata: dict, workers: int = 1,
                setup: Callable | None = None, progress: bool = True, desc: str = "", backend: str = "local",
                address: str | None = None, rrd: str = "all",
                summarize: Callable[[list[dict]], str] | None = None) -> list[dict]:
    """Process `items` over `workers` processes (spawned; backend "local") or Ray actors (backend
    "ray", on the cluster at `address`, or a local instance of `workers` CPUs when None); returns
    the summaries in arrival order. rrd: "all" | "failures" | "none", which problems the shards' .rrd
    files hold (`work` ends each problem with `rec.end_problem(failed=...)`). summarize(summaries so
    far) -> a short text shown live beside the progress bar (e.g. success per initializer)."""
    check_backend(backend, address)
    if not items:
        return []
    stamp = time.strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:6]
    n = max(1, min(workers, len(items)))
    shards = [f"{prefix}-{stamp}-w{k}" for k in range(n)]
    with ProgressBar(summarize, total=len(items), desc=desc, disable=not progress, unit="problem") as bar:
        if backend == "ray":
            from fmlog.batch.backends.ray import run_ray

            return run_ray(items, work, out_dir, shards, metadata, setup, bar, address, rrd)
        from fmlog.batch.backends.local import run_local

        return run_local(items, work, out_dir, shards, metadata, setup, bar, desc or prefix, rrd)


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
