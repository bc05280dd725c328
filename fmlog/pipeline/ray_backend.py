"""The Ray backend of `run_sharded`: the same per-item function on a Ray cluster, the same shards.

Where the local pool (`fmlog.pipeline.shards`) starts W processes, this starts W Ray actors (one
CPU each); actor k opens the shard `<prefix>-<stamp>-w<k>.mcap/.rrd` in `out_dir`, exactly as
local worker k would, and the driver hands items to whichever actor is free (the per-item work
depends only on the item, so the shards hold the same problems and arrays as a local run's; only
which shard holds which problem may differ). `out_dir` must be a folder every node can write (on
one machine any folder; on a cluster a shared filesystem). With no address a local Ray instance
of W CPUs is started for the run; `address` ("auto", "ray://host:10001" or "host:6379") joins an
existing cluster, on whose nodes fmlog must be installed. Killing the driver kills its actors;
their unfinished shards are salvaged by the next run like a local pool's.
"""

from __future__ import annotations

import os
from typing import Callable

from fmlog.errors import ConfigError, FmlogError


def _import_ray():
    try:
        import ray
    except ImportError as err:
        raise ConfigError(f"--backend ray: Ray is not installed ({err}); install the extra: "
                          "pip install -e '.[ray]'") from None
    return ray


class _ShardWorker:
    """One worker: its own recorder shard, its setup state, items one at a time."""

    def __init__(self, work, setup, out_dir: str, shard: str, metadata: dict, rrd: str = "all"):
        import torch

        from fmlog.record import Recorder

        torch.set_num_threads(1)
        self.work = work
        self.state = setup() if setup is not None else None
        from fmlog.pipeline.shards import ShardFiles, part_name

        self.files = ShardFiles(lambda part: Recorder(out_dir, name=part_name(shard, part), metadata=metadata, rrd=rrd))

    def process(self, item) -> dict:
        return self.work(item, self.files.next(), self.state)

    def close(self) -> bool:
        self.files.close()
        return True


def _init(ray, workers: int, address: str | None) -> bool:
    """Connect to (or start) Ray; True if this call started it (and so must shut it down)."""
    if ray.is_initialized():
        return False
    env = {"env_vars": {"OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}}
    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, runtime_env=env,
                 configure_logging=False)
    else:
        try:
            ray.init(address=address, log_to_driver=False, runtime_env=env, configure_logging=False)
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise ConfigError(f"--address {address!r}: cannot join a Ray cluster there ({err}); give the head's "
                              "address (host:6379, ray://host:10001) or 'auto' on a cluster node") from None
    return True


def run_ray(items: list, work: Callable, out_dir, shards: list[str], metadata: dict, setup: Callable | None,
            bar, address: str | None = None, rrd: str = "all") -> list[dict]:
    """Process `items` on one Ray actor per shard name; returns the summaries in arrival order."""
    ray = _import_ray()
    started = _init(ray, len(shards), address)
    try:
        actor_cls = ray.remote(num_cpus=1, max_restarts=0)(_ShardWorker)
        actors = [actor_cls.remote(work, setup, str(out_dir), shard, metadata, rrd) for shard in shards]
        todo = list(reversed(items))
        pending = {}
        for a in actors:
            if todo:
                pending[a.process.remote(todo.pop())] = a
        summaries = []
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            actor = pending.pop(done[0])
            try:
                summaries.append(ray.get(done[0]))
            except ray.exceptions.RayError as err:
                raise FmlogError(f"ray worker failed: {err}; run the same command again to resume") from None
            bar.record(summaries[-1])
            if todo:
                pending[actor.process.remote(todo.pop())] = actor
        ray.get([a.close.remote() for a in actors])
        return summaries
    finally:
        if started:
            ray.shutdown()
