"""The readers' way into an MCAP: the asked topics' chunks by the summary's index, and the metadata records.

`walk_topics` reads only the chunks holding the asked topics (`mcap_check.walk_indexed`: each chunk
decompressed with a cap and split by mcap's `breakup_chunk`; without an intact summary, the full
walk, which reads every intact chunk and counts what was lost). `metadata` reads the metadata
records through mcap's reader: `iter_metadata` (by the summary's metadata index) when the summary
passes its CRC, else mcap's `StreamReader` over the top-level records, no chunk decompressed, until
the data ends or a record breaks. Neither raises for damage: `McapScan.problems` says what was found.
"""

from __future__ import annotations

import mmap
from pathlib import Path
from typing import Iterator

from fmlog.record.mcap_check import walk, walk_indexed
from fmlog.record.mcap_parse import MAGIC, McapScan, read_footer, summary_checks_out


def _intact_summary(path: Path) -> bool:
    """Does the file end in a footer whose summary section passes its CRC?"""
    size = path.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        if bytes(data[:len(MAGIC)]) != MAGIC:
            return False
        footer = read_footer(data, size, McapScan(str(path)))
        return footer is not None and footer.summary_start != 0 and summary_checks_out(data, size, footer)


def walk_topics(path, topics, scan: McapScan | None = None,
                time_ranges: list[tuple[int, int]] | None = None) -> Iterator[tuple[object, object, object]]:
    """Every intact message of `topics` (None: all, by the full walk) as (schema, channel, message),
    in file order (within `time_ranges`, when given): only the chunks the summary's index names for `topics`, each decompressed with a
    cap, CRC-checked and split by mcap's `breakup_chunk` (`mcap_check.walk_indexed`). `scan` says what
    was found (no problems for an intact file).

    Not mcap's `SeekingReader.iter_messages`: it decompresses each chunk to whatever size its
    compressed frame declares (`lz4.frame.decompress` with no limit at all) before any check, so a
    33 KB file with an intact summary and one crafted zstd chunk took it past 1 GB and minutes of CPU
    (killed), where this walk calls it corrupt in 0.2 s and 31 MB."""
    path = Path(path)
    scan = scan if scan is not None else McapScan(str(path))
    if topics is None:
        yield from walk(path, None, scan=scan)
    else:
        yield from walk_indexed(path, topics, scan, time_ranges)


def metadata(path) -> dict:
    """The metadata records of a file ({name: {key: value}}), read without decompressing any chunk: by
    the summary's metadata index (mcap's `iter_metadata`) when the summary is intact, else by mcap's
    StreamReader over the top-level records, up to the end of the data or the first damaged record."""
    from mcap.records import DataEnd, Metadata
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    path = Path(path)
    found: dict = {}
    with open(path, "rb") as f:
        try:
            if _intact_summary(path):
                records = make_reader(f).iter_metadata()
            else:
                records = StreamReader(f, emit_chunks=True, record_size_limit=path.stat().st_size).records
            for rec in records:
                if isinstance(rec, Metadata):
                    found.setdefault(rec.name, dict(rec.metadata))
                elif isinstance(rec, DataEnd):
                    break
        except Exception:  # noqa: BLE001 - damage ends the read: what came before it is the answer
            pass
    return found
