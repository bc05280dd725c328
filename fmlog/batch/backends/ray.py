"""The Ray backend of `run_sharded`: the same per-item function on a Ray cluster, the same shards.

Where the local pool (`fmlog.batch.shards`) starts W processes, this starts W Ray actors (one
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

from fmlog.batch.worker import ShardWorker, deal
from fmlog.errors import ConfigError, FmlogError


def _import_ray():
    try:
        import ray
    except ImportError as err:
        raise ConfigError(f"--backend ray: Ray is not installed ({err}); install the extra: "
                          "pip install -e '.[ray]'") from None
    return ray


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
        actor_cls = ray.remote(num_cpus=1, max_restarts=0)(ShardWorker)
        actors = [actor_cls.remote(work, setup, str(out_dir), shards, k, metadata, rrd) for k in range(len(shards))]
        todo = [list(reversed(share)) for share in deal(items, len(shards))]  # actor k: items k, k+n, ... in order
        pending = {}
        for k, a in enumerate(actors):
            if todo[k]:
                pending[a.process.remote(todo[k].pop())] = k
        summaries = []
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            k = pending.pop(done[0])
            try:
                summaries.append(ray.get(done[0]))
            except ray.exceptions.RayError as err:
                raise FmlogError(f"ray worker failed: {err}; run the same command again to resume") from None
            bar.record(summaries[-1])
            if todo[k]:
                pending[actors[k].process.remote(todo[k].pop())] = k
        ray.get([a.close.remote() for a in actors])
        return summaries
    finally:
        if started:
            ray.shutdown()
