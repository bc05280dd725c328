"""Stacked arrays handed from a reader process to its parent through one POSIX shared-memory block.

Pickling a shard's ~100 MB of clouds through a process pool's pipe cost about a second of wall time
for a paper-size dataset folder. A shared block costs one copy in the reader (stacking straight into
it) and one in the parent (`np.concatenate` out of it). `fmlog.batch.dataset` uses it when the
shared-memory file system has room for the block with `HEADROOM_BYTES` to spare; otherwise the
arrays travel pickled, as before.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

HEADROOM_BYTES = 256 * 2**20  # left free in /dev/shm (a full tmpfs kills the writer with SIGBUS)
_ALIGN = 64


@dataclass
class SharedArrays:
    """Where one reader's arrays lie: a shared-memory block `name` and, per array, (offset, shape, dtype)."""

    name: str
    layout: dict

    def views(self):
        """(the attached block, {name: read-only view}); close the block with `release`."""
        from multiprocessing import shared_memory

        block = shared_memory.SharedMemory(name=self.name)
        out = {}
        for key, (offset, shape, dtype) in self.layout.items():
            a = np.ndarray(shape, dtype=np.dtype(dtype), buffer=block.buf, offset=offset)
            a.flags.writeable = False
            out[key] = a
        return block, out


def release(block) -> None:
    """Detach and free a block from `SharedArrays.views` (after every view of it is gone)."""
    block.close()
    block.unlink()


def stack_shared(parts: dict) -> SharedArrays | None:
    """np.stack of each list of equal-shape arrays, written into one new shared block; None when the
    shared-memory file system lacks the room (the caller then sends the arrays another way)."""
    from multiprocessing import shared_memory

    layout, size = {}, 0
    for key, arrays in parts.items():
        shape, dtype = (len(arrays), *arrays[0].shape), arrays[0].dtype
        layout[key] = (size, shape, dtype.str)
        nbytes = int(np.prod(shape)) * dtype.itemsize
        size += (nbytes + _ALIGN - 1) // _ALIGN * _ALIGN
    if size == 0 or not _room_for(size):
        return None
    block = shared_memory.SharedMemory(create=True, size=size)
    try:
        for key, arrays in parts.items():
            offset, shape, dtype = layout[key]
            np.stack(arrays, out=np.ndarray(shape, dtype=np.dtype(dtype), buffer=block.buf, offset=offset))
    except BaseException:
        release(block)
        raise
    block.close()  # the parent attaches by name and frees it
    return SharedArrays(block.name, layout)


def _room_for(size: int) -> bool:
    try:
        st = os.statvfs("/dev/shm")
    except OSError:
        return False
    return st.f_bavail * st.f_frsize >= size + HEADROOM_BYTES
