"""The one worker loop of a batch run: a shard's recorder, its setup state, items one at a time.

Both backends run exactly this (`fmlog.batch.backends.local` in spawned processes, `.ray` as Ray
actors), so a shard is the same file whichever ran it: `<prefix>-<stamp>-w<k>.mcap/.rrd` in
`out_dir`, one Rerun recording for the whole run (`rerun_recording` = `<prefix>-<stamp>`), and
worker k of n numbering its problems k+1, k+1+n, ... (items are dealt out round-robin, `deal`), so
the `problem` timeline follows the run's item order on either backend.
"""

from __future__ import annotations

from typing import Callable

MAX_PROBLEMS_PER_SHARD = 1000
"""Items per shard file. MCAP channel ids are 16-bit and every (topic, problem) has its own channel
(a generate problem ~33 channels, an eval problem ~19), so one file holds at most ~2,000 generate
problems: a worker moves on to a new file (`<shard>-1`, `<shard>-2`, ...) after this many items."""


def part_name(shard: str, part: int) -> str:
    """The file name of part `part` of a worker's shard: `<shard>`, then `<shard>-1`, `<shard>-2`, ..."""
    return shard if part == 0 else f"{shard}-{part}"


def deal(items: list, n: int) -> list[list]:
    """Items dealt out round-robin to n workers: worker k gets items k, k+n, k+2n, ..."""
    return [items[k::n] for k in range(n)]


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


class ShardWorker:
    """Worker k of a run: `process(item)` runs `work(item, rec, state)` on the shard's recorder and
    returns its summary; `close()` finishes the shard's files. `setup()` builds the state once."""

    def __init__(self, work: Callable, setup: Callable | None, out_dir: str, shards: list[str], k: int,
                 metadata: dict, rrd: str = "all"):
        import torch

        torch.set_num_threads(1)
        self.work = work
        self.files = ShardFiles(lambda part: shard_recorder(out_dir, shards, k, metadata, part, rrd))
        self.state = setup() if setup is not None else None

    def process(self, item) -> dict:
        return self.work(item, self.files.next(), self.state)

    def close(self) -> bool:
        self.files.close()
        return True
