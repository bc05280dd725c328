"""The one worker loop of a batch run: a shard's recorder, its setup state, items one at a time.

Both backends run exactly this (`fmlog.batch.backends.local` in spawned processes, `.ray` as Ray
actors), so a shard is the same file whichever ran it: `<prefix>-<stamp>-w<k>.mcap/.rrd` in
`out_dir`, one Rerun recording for the whole run (`rerun_recording` = `<prefix>-<stamp>`), and
worker k of n numbering its problems k+1, k+1+n, ... (items are dealt out round-robin, `deal`), so
the `problem` timeline follows the run's item order on either backend.
"""

from __future__ import annotations

from typing import Any, Callable

from fmlog.record.protocol import RecorderProtocol


def deal(items: list, n: int) -> list[list]:
    """Items dealt out round-robin to n workers: worker k gets items k, k+n, k+2n, ..."""
    return [items[k::n] for k in range(n)]


def shard_recorder(out_dir, shards: list[str], k: int, metadata: dict, rrd: str = "all") -> RecorderProtocol:
    """The Recorder of shard k: the shards of one run share one Rerun recording (their folder opens as
    one view), and worker k numbers its problems k+1, k+1+n, ... (items are dealt out round-robin), so
    the `problem` timeline follows the run's item order. rrd: which problems its .rrd holds (`Recorder`).
    One file holds any number of problems (one MCAP channel per topic, a problem is a time window)."""
    from fmlog.record import Recorder

    rec = Recorder(out_dir, name=shards[k], metadata=metadata, rerun_recording=shards[k].rsplit("-w", 1)[0], rrd=rrd)
    rec.number_problems(k + 1, len(shards))
    return rec


class ShardWorker:
    """Worker k of a run: `process(item)` runs `work(item, rec, state)` on the shard's recorder and
    returns its summary; `close()` finishes the shard's files. `setup()` builds the state once."""

    def __init__(self, work: Callable[[Any, RecorderProtocol, Any], dict], setup: Callable[[], Any] | None,
                 out_dir: str, shards: list[str], k: int,
                 metadata: dict, rrd: str = "all"):
        import torch

        torch.set_num_threads(1)
        self.work = work
        self.make = lambda: shard_recorder(out_dir, shards, k, metadata, rrd)
        self.rec: RecorderProtocol | None = None
        self.state = setup() if setup is not None else None

    def process(self, item) -> dict:
        if self.rec is None:  # opened with the first item: a worker with nothing to do writes no file
            self.rec = self.make()
        return self.work(item, self.rec, self.state)

    def close(self) -> bool:
        if self.rec is not None:
            self.rec.close()
            self.rec = None
        return True
