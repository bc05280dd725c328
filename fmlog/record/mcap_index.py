"""The readers' side of the MCAP walk: only the chunks holding the asked topics, and the metadata records.

`walk_topics` reads an intact file through its summary's chunk index (touching only the chunks of
the asked topics, each still decompressed and CRC-checked) and falls back to the full
`mcap_check` walk when the summary is missing or damaged; `metadata` reads the metadata records
without decompressing any chunk. Neither raises for damage: `McapScan.problems` says what was found.
"""

from __future__ import annotations

import mmap
from pathlib import Path
from typing import Iterator

from fmlog.record.mcap_check import (KNOWN_OPS, MAGIC, OP_CHUNK, OP_DATA_END, OP_MESSAGE_INDEX, OP_METADATA,
                                     McapScan, _chunk, _u64, _Walk, _walk_data, parse_record, read_summary, walk)


def walk_topics(path, topics, scan: McapScan | None = None) -> Iterator[tuple[str, object, object]]:
    """The readers' walk: with an intact summary only the chunks holding `topics` (from the chunk
    index) are read and checked; otherwise the full walk. `scan.problems` says what was damaged."""
    path = Path(path)
    scan = scan if scan is not None else McapScan(str(path))
    size = path.stat().st_size
    if size == 0 or topics is None:
        yield from walk(path, topics, scan=scan)
        return
    topics = set(topics)
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        summary = read_summary(data, size, scan)
        indexed = (summary is not None and not scan._damaged and summary.chunk_index
                   and all(ci.message_index_offsets for ci in summary.chunk_index))
        if bytes(data[:8]) != MAGIC:
            scan.problem("does not start with the MCAP magic")
        w = _Walk(data, size, scan, topics, False)
        if indexed:
            yield from _indexed_chunks(w, summary)
        else:
            yield from _walk_data(w, summary)
            scan.expected = summary.expected if summary is not None else None
    scan.finish()
    if indexed:
        scan.lost = w.indexed_lost


def _indexed_chunks(w: _Walk, summary):
    data, size, scan = w.data, w.size, w.scan
    wanted = {cid for cid, ch in scan.channels.items() if ch.topic in w.topics}
    scan._data_end = True
    for ci in sorted(summary.chunk_index, key=lambda c: c.chunk_start_offset):
        if not wanted.intersection(ci.message_index_offsets):
            continue
        pos, rec = ci.chunk_start_offset, None
        if pos + 9 <= size and data[pos] == OP_CHUNK and pos + ci.chunk_length <= size:
            try:
                rec = parse_record(OP_CHUNK, bytes(data[pos + 9: pos + 9 + _u64(data, pos + 1)]))
            except Exception:  # noqa: BLE001 - reported by _chunk as an unreadable chunk
                rec = None
        bad = scan.bad_chunks
        yield from _chunk(w, rec, pos)
        if scan.bad_chunks > bad and w.indexed_lost is not None:
            w.indexed_lost = _indexed_count(data, size, ci, w.indexed_lost)


def _indexed_count(data, size: int, ci, so_far: int) -> int | None:
    """so_far + the messages a chunk held, from its message index records (None if one is unreadable)."""
    total = so_far
    for offset in ci.message_index_offsets.values():
        try:
            if data[offset] != OP_MESSAGE_INDEX or offset + 9 > size:
                return None
            total += len(parse_record(OP_MESSAGE_INDEX, bytes(data[offset + 9: offset + 9 + _u64(data, offset + 1)])).records)
        except Exception:  # noqa: BLE001 - an unreadable index: the count is unknown
            return None
    return total


def metadata(path) -> dict:
    """The metadata records of a file ({name: {key: value}}), read without decompressing any chunk."""
    path = Path(path)
    scan = McapScan(str(path))
    size = path.stat().st_size
    if size < 9:
        return {}
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        pos = len(MAGIC)
        while pos + 9 <= size:
            op, ln = data[pos], _u64(data, pos + 1)
            if op not in KNOWN_OPS or pos + 9 + ln > size or op == OP_DATA_END:
                break
            if op == OP_METADATA:
                try:
                    rec = parse_record(op, bytes(data[pos + 9: pos + 9 + ln]))
                    scan.metadata.setdefault(rec.name, dict(rec.metadata))
                except Exception:  # noqa: BLE001 - a damaged metadata record is simply absent
                    pass
            pos += 9 + ln
    return scan.metadata
