"""Reading an MCAP record by record, trusting nothing: the integrity walk behind verify, salvage and the readers.

Every record header is checked against the file size, every chunk is decompressed and its CRC
compared, the data-section and summary CRCs are checked, message indexes are compared with the
chunks they index, and (with `decode=True`) every message is parsed with its schema. A damaged
record is skipped: the walk resynchronises on the next chunk (from the summary's chunk index when
that is intact, else by searching for a chunk header), so every intact chunk before and after
damage is read. `McapScan` says what was found: state complete | truncated | corrupt | unfinished,
the exact number of readable messages and, where it can be known, of lost ones (from the summary's
statistics, or from gaps in the writer's run-wide message sequence numbers).
"""

from __future__ import annotations

import mmap
import zlib
from pathlib import Path
from typing import Iterator

from mcap import records as R
from mcap.opcode import Opcode

from fmlog.record.decoding import FileDecoders, is_fmlog_schema
from fmlog.record.mcap_parse import (CHUNK_OPS, KNOWN_OPS, MAGIC, McapScan, Summary, chunk_records, next_chunk_start,
                                     parse_record, read_summary, u64)


class _Walk:
    """One pass over the data section or over the indexed chunks (state shared by the record handlers)."""

    def __init__(self, data, size: int, scan: McapScan, topics, decode: bool,
                 time_ranges: list[tuple[int, int]] | None = None):
        self.data, self.size, self.scan, self.topics, self.decode = data, size, scan, topics, decode
        self.time_ranges = time_ranges  # None: every log time
        self.last_chunk: dict | None = None  # channel id -> message count of the last good chunk
        self.indexed_lost: int | None = 0  # messages of the unreadable chunks, from their message indexes
        self.decoders = FileDecoders()  # verify's parse check: each payload by the schema the file carries

    def messages(self, records) -> Iterator[tuple[R.Schema | None, R.Channel, R.Message]]:
        scan, counts = self.scan, {}
        for r in records:
            if isinstance(r, R.Schema):
                scan.schemas.setdefault(r.id, r)
            elif isinstance(r, R.Channel):
                scan.channels.setdefault(r.id, r)
            else:
                ch = scan.channels.get(r.channel_id)
                sc = scan.schemas.get(ch.schema_id) if ch is not None else None
                if ch is None:
                    scan.problem(f"message on channel {r.channel_id}, whose channel record was lost")
                    continue
                if self.decode and not self._decodes(sc, ch, r.data):
                    continue
                counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                scan.messages += 1
                scan.sequences.append(r.sequence)
                if (self.topics is None or ch.topic in self.topics) and self.overlaps(r.log_time, r.log_time):
                    yield sc, ch, r
        self.last_chunk = counts

    def overlaps(self, first_ns: int, last_ns: int) -> bool:
        """Does [first_ns, last_ns] meet one of the asked time ranges (always, when none were asked)?"""
        return self.time_ranges is None or any(first_ns <= b and a <= last_ns for a, b in self.time_ranges)

    def _decodes(self, schema, channel, payload: bytes) -> bool:
        """Does the payload parse by its own schema (mcap-protobuf's DecoderFactory) into fmlog's view?"""
        name = schema.name if schema is not None else ""
        if not is_fmlog_schema(name):
            return True  # a schema fmlog does not write (a foreign recording): its chunk CRC is the check
        try:
            self.decoders.fields(schema, channel, payload)
            return True
        except Exception as err:  # noqa: BLE001 - an unparsable message is damage, whatever the error
            self.scan.problem(f"a {name} message does not parse ({type(err).__name__})")
            return False

    def index(self, rec) -> None:
        """A message index must agree with the chunk before it."""
        if self.last_chunk is not None and self.last_chunk.get(rec.channel_id, 0) != len(rec.records):
            self.scan.problem(f"message index of channel {rec.channel_id} disagrees with its chunk")

    def record_at(self, op: int, pos: int):
        """The record of opcode `op` said to start at byte `pos`, or None where it is not there whole."""
        data, size = self.data, self.size
        if pos + 9 > size or data[pos] != op or pos + 9 + u64(data, pos + 1) > size:
            return None
        try:
            return parse_record(op, bytes(data[pos + 9: pos + 9 + u64(data, pos + 1)]))
        except ValueError:
            return None

    def chunk(self, rec, pos: int):
        """Every message of the chunk record `rec` (None: unreadable) at byte `pos`."""
        self.scan.chunks += 1
        try:
            records = chunk_records(rec) if rec is not None else None
        except Exception as err:  # noqa: BLE001 - any failure to decode the chunk loses the chunk
            self.scan.problem(f"chunk at byte {pos} unreadable ({type(err).__name__}: {str(err)[:80]})")
            records = None
        if records is None:
            self.scan.bad_chunks += 1
            self.last_chunk = None
            return
        yield from self.messages(records)


def _mapped(path: Path, scan: McapScan):
    """The file's bytes (mmap), or None for an empty file (noted in `scan`)."""
    if path.stat().st_size == 0:
        scan.problem("empty file")
        return None
    with open(path, "rb") as f:
        return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)


def walk(path, topics=None, decode: bool = False, scan: McapScan | None = None) -> Iterator[tuple[R.Schema | None, R.Channel, R.Message]]:
    """Yield (schema, channel, message) records of every intact message (of `topics`), in file order
    (the triple mcap's own `iter_messages` yields; schema None for a schemaless channel).

    Fills `scan` (state, counts, problems). Never raises for damage; raises OSError if unreadable."""
    path = Path(path)
    scan = scan if scan is not None else McapScan(str(path))
    topics = None if topics is None else set(topics)
    data = _mapped(path, scan)
    if data is not None:
        with data:
            size = len(data)
            summary = read_summary(data, size, scan)
            scan.expected = summary.expected if summary is not None else None
            if bytes(data[:8]) != MAGIC:
                scan.problem("does not start with the MCAP magic")
            yield from _walk_data(_Walk(data, size, scan, topics, decode), summary)
    scan.finish()


def walk_indexed(path, topics, scan: McapScan | None = None,
                 time_ranges: list[tuple[int, int]] | None = None) -> Iterator[tuple[R.Schema | None, R.Channel, R.Message]]:
    """The readers' walk: with an intact summary only the chunks holding `topics` (from the chunk
    index) are read, each checked, and the messages of an unreadable one counted from its message
    indexes; without one, the full `walk`. `time_ranges` [(first, last) log time ns, inclusive]: only
    the messages inside one of them, and (by the chunk index's message start / end times) only the
    chunks that can hold such messages: a time-range query answered by the file's own index."""
    path = Path(path)
    scan = scan if scan is not None else McapScan(str(path))
    topics = set(topics)
    data = _mapped(path, scan)
    if data is None:
        scan.finish()
        return
    with data:
        size = len(data)
        summary = read_summary(data, size, scan)
        indexed = (summary is not None and not scan.damaged and summary.chunk_index
                   and all(ci.message_index_offsets for ci in summary.chunk_index))
        if bytes(data[:8]) != MAGIC:
            scan.problem("does not start with the MCAP magic")
        w = _Walk(data, size, scan, topics, False, time_ranges)
        if indexed:
            yield from _indexed_chunks(w, summary)
        else:
            yield from _walk_data(w, summary)
            scan.expected = summary.expected if summary is not None else None
    scan.finish()
    if indexed:
        scan.lost = w.indexed_lost


def _indexed_chunks(w: _Walk, summary: Summary):
    scan = w.scan
    wanted = {cid for cid, ch in scan.channels.items() if ch.topic in w.topics}
    scan.data_end = True
    for ci in sorted(summary.chunk_index, key=lambda c: c.chunk_start_offset):
        if not wanted.intersection(ci.message_index_offsets) or not w.overlaps(ci.message_start_time,
                                                                               ci.message_end_time):
            continue
        rec = w.record_at(Opcode.CHUNK, ci.chunk_start_offset) if ci.chunk_length <= w.size else None
        bad = scan.bad_chunks
        yield from w.chunk(rec, ci.chunk_start_offset)
        if scan.bad_chunks > bad and w.indexed_lost is not None:
            w.indexed_lost = _indexed_count(w, ci, w.indexed_lost)


def _indexed_count(w: _Walk, ci, so_far: int) -> int | None:
    """so_far + the messages a chunk held, from its message index records (None if one is unreadable)."""
    total = so_far
    for offset in ci.message_index_offsets.values():
        rec = w.record_at(Opcode.MESSAGE_INDEX, offset)
        if rec is None:
            return None
        total += len(rec.records)
    return total


def _walk_data(w: _Walk, summary: Summary | None) -> Iterator[tuple[R.Schema | None, R.Channel, R.Message]]:
    """The data section record by record; at a damaged record header, resume at the next chunk."""
    data, size, scan = w.data, w.size, w.scan
    pos = len(MAGIC)
    while pos < size:
        op = data[pos]
        ln = u64(data, pos + 1) if size - pos >= 9 else None
        if ln is None or op not in KNOWN_OPS or pos + 9 + ln > size:
            nxt = next_chunk_start(data, pos, size, summary)
            if nxt is None or nxt <= pos:
                _torn_tail(scan, pos, size, op, ln)
                return
            scan.problem(f"damaged record header at byte {pos}; resumed at the chunk at byte {nxt}")
            pos, w.last_chunk = nxt, None
            continue
        try:
            rec = parse_record(op, bytes(data[pos + 9: pos + 9 + ln]))
        except ValueError as err:
            scan.problem(f"record of opcode {op} at byte {pos} unreadable ({type(err).__name__})")
            rec = None
        if op == Opcode.CHUNK:
            yield from w.chunk(rec, pos)
        elif rec is None:
            w.last_chunk = None
        elif op == Opcode.MESSAGE_INDEX:
            w.index(rec)
        elif op == Opcode.HEADER:
            scan.library = rec.library
        elif op == Opcode.METADATA:
            scan.metadata.setdefault(rec.name, dict(rec.metadata))
        elif op in CHUNK_OPS:
            yield from w.messages([rec])
        elif op == Opcode.DATA_END:
            _data_end(scan, data, pos, rec, summary)
            return
        pos += 9 + ln
    scan.torn = True
    scan.problem(f"the file ends at byte {size} before its summary (no data-end record)", damaged=False)


def _torn_tail(scan: McapScan, pos: int, size: int, op: int, ln) -> None:
    scan.lost_bytes = size - pos
    if scan.footer:
        scan.problem(f"damaged record at byte {pos} of {size} before the summary")
        return
    scan.torn = True
    if ln is not None and op not in KNOWN_OPS:
        scan.problem(f"garbage from byte {pos} to the end ({size - pos} bytes)")
    else:
        scan.problem(f"the file is cut at byte {size} inside a record starting at byte {pos}", damaged=False)


def _data_end(scan: McapScan, data, pos: int, rec, summary: Summary | None) -> None:
    scan.data_end = True
    if rec.data_section_crc and zlib.crc32(data[:pos]) != rec.data_section_crc:
        scan.problem("data section fails its CRC")
    garbage = _after_closing_magic(data, pos + 9 + u64(data, pos + 1), len(data)) if not scan.footer else None
    if garbage:
        scan.problem(f"{garbage[1]:,} bytes after the closing magic at byte {garbage[0]:,} (the file ends there)")
    elif not scan.footer and scan.tail_magic:
        scan.problem("the summary or footer after the data section is damaged")
    elif not scan.footer:
        scan.torn = True
        scan.problem("the summary and footer after the data are missing", damaged=False)
    elif summary is None and scan.expected is None and u64(data, pos + 1) == 4:
        pass  # a file written without a summary: nothing more to check
    elif summary is not None and summary.start != pos + 13:
        scan.problem("the footer's summary offset does not follow the data section")


def _after_closing_magic(data, pos: int, size: int) -> tuple[int, int] | None:
    """(end of the file's own closing magic, bytes after it) when the records after the data section
    run through a footer and the closing magic with bytes left over, else None."""
    while pos + 9 <= size:
        op, ln = data[pos], u64(data, pos + 1)
        if op not in KNOWN_OPS or pos + 9 + ln > size:
            return None
        pos += 9 + ln
        if op == Opcode.FOOTER:
            end = pos + len(MAGIC)
            return (end, size - end) if bytes(data[pos:end]) == MAGIC and end < size else None
    return None
