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

import io
import mmap
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from fmlog.record import mcap_records as _fast

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_DATA_END = 8, 0x0B, 0x0C, 0x0F
KNOWN_OPS = set(range(1, 0x10))
FMLOG_LIBRARIES = ("fmlog.record", "fmlog.record.salvage")
MAX_CHUNK_BYTES = 256 << 20  # an uncompressed chunk larger than this is damage (fmlog's are 64 KiB, one message
# larger than that has a chunk of its own: the largest, a paper dataset problem's clouds and images, is a few MiB)
MAX_RATIO = 1_100  # largest uncompressed/compressed of an honest chunk (zstd and lz4 top out near 255:1 on real data,
# ~1,000:1 on long runs of one byte); a larger declared size is a bomb or a damaged size field
RATIO_FREE_BYTES = 16 << 20  # a chunk declaring at most this many bytes is decompressed whatever its ratio
_FOOTER_LEN = 1 + 8 + 20


@dataclass
class McapScan:
    """What a walk found in one file (see the module docstring)."""

    path: str
    state: str = "complete"
    messages: int = 0
    lost: int | None = 0  # exact lost messages; None when it cannot be known (a torn tail)
    lost_at_least: int = 0
    lost_bytes: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    expected: int | None = None  # message count from the summary statistics
    library: str = ""
    problems: list[str] = field(default_factory=list)
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)  # name -> {key: value}
    _damaged: bool = False
    _torn: bool = False
    _data_end: bool = False
    _footer: bool = False
    _tail_magic: bool = False
    _seqs: list = field(default_factory=list)

    def problem(self, text: str, damaged: bool = True) -> None:
        self._damaged |= damaged
        if len(self.problems) < 20:
            self.problems.append(text)

    def finish(self) -> None:
        """Decide the state and the lost count from what the walk saw."""
        complete = self._footer and not self._damaged and not self._torn
        if str(self.path).endswith(".part"):
            self.state = "unfinished"
        elif complete:
            self.state = "complete"
        elif self._damaged:
            self.state = "corrupt"
        else:
            self.state = "truncated"
        gaps = self._sequence_gaps()
        self.lost_at_least = max(gaps or 0, self.bad_chunks and 1)
        if self.expected is not None:
            self.lost = max(self.expected - self.messages, 0)
        elif gaps is not None and self._data_end:
            self.lost = gaps
        elif self._data_end and not self.bad_chunks:
            self.lost = 0
        else:
            self.lost = None
        if self.state == "complete" and self.lost:
            self.state = "corrupt"

    def _sequence_gaps(self) -> int | None:
        """Messages missing between the first and the last readable one, by the writer's sequence numbers."""
        if self.library not in FMLOG_LIBRARIES or self.library == "fmlog.record.salvage" or not self._seqs:
            return None
        seqs = self._seqs
        if len(set(seqs)) != len(seqs):
            return None
        return max(seqs) + 1 - len(seqs)


@dataclass
class _Summary:
    start: int
    chunk_offsets: list
    chunk_index: list
    expected: int | None


_FAST_PARSERS = {OP_CHANNEL: _fast.channel, OP_MESSAGE: _fast.message, OP_CHUNK: _fast.chunk,
                 OP_MESSAGE_INDEX: _fast.message_index, OP_CHUNK_INDEX: _fast.chunk_index,
                 OP_STATISTICS: _fast.statistics}


def _u64(data, pos: int) -> int:
    return struct.unpack_from("<Q", data, pos)[0]


def parse_record(op: int, content: bytes):
    """One record's content -> mcap record object; raises on any inconsistency (bytes left over, short data).

    The six frequent records go through `mcap_records`' struct parsers, the rest through the library."""
    fast = _FAST_PARSERS.get(op)
    if fast is not None:
        return fast(content)
    from mcap import records as R
    from mcap.data_stream import ReadDataStream

    classes = {OP_HEADER: R.Header, OP_FOOTER: R.Footer, OP_SCHEMA: R.Schema, OP_METADATA: R.Metadata,
               OP_DATA_END: R.DataEnd, 0x09: R.Attachment, 0x0A: R.AttachmentIndex, 0x0D: R.MetadataIndex,
               0x0E: R.SummaryOffset}
    stream = ReadDataStream(io.BytesIO(content))
    record = classes[op].read(stream)
    if stream.count != len(content):
        raise ValueError(f"record of opcode {op} has {len(content) - stream.count} unread bytes")
    return record


def decompressed(chunk) -> bytes:
    """A chunk's records, decompressed with a cap: the declared uncompressed size is checked against
    MAX_CHUNK_BYTES and against what the compressed length can hold (MAX_RATIO) before any
    decompression, and the decompressor never produces more than that size plus one byte, so a
    decompression bomb costs bounded time and memory and reads as damage (ValueError)."""
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise ValueError(f"declared uncompressed size {size:,} bytes is over the limit of {MAX_CHUNK_BYTES:,}")
    if chunk.compression == "":
        raw = chunk.data
    elif chunk.compression in ("zstd", "lz4"):
        if size > max(len(chunk.data) * MAX_RATIO, RATIO_FREE_BYTES):
            raise ValueError(f"declared uncompressed size {size:,} bytes from {len(chunk.data):,} compressed "
                             f"is over {MAX_RATIO}:1")
        if chunk.compression == "zstd":
            import zstandard

            parts, got = [], 0
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data), read_across_frames=True) as r:
                while got <= size:
                    part = r.read(size + 1 - got)
                    if not part:
                        break
                    parts.append(part)
                    got += len(part)
            raw = b"".join(parts)
        else:
            import lz4.frame

            raw = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
    else:
        raise ValueError(f"unknown compression {chunk.compression!r}")
    if len(raw) != size:
        got = f"more than {size:,}" if len(raw) > size else f"{len(raw):,}"
        raise ValueError(f"decompressed to {got} bytes, header says {size:,}")
    return raw


def chunk_records(chunk) -> list:
    """Decompress one chunk (`decompressed`), check its CRC, parse its records (schemas, channels,
    messages: the only records a chunk may hold)."""
    raw = decompressed(chunk)
    if chunk.uncompressed_crc and zlib.crc32(raw) != chunk.uncompressed_crc:
        raise ValueError("CRC mismatch")
    out, pos = [], 0
    while pos < len(raw):
        if len(raw) - pos < 9:
            raise ValueError("torn record at the end of the chunk")
        op, ln = raw[pos], _u64(raw, pos + 1)
        if pos + 9 + ln > len(raw):
            raise ValueError(f"record at chunk byte {pos} overruns the chunk")
        if op not in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            raise ValueError(f"record of opcode {op:#04x} at chunk byte {pos}; a chunk holds schemas, channels and "
                             "messages only")
        out.append((op, parse_record(op, raw[pos + 9: pos + 9 + ln])))
        pos += 9 + ln
    return out


def _plausible_chunk(data, q: int, size: int) -> bool:
    """Does a chunk record (opcode, length, header fields) start at byte q?"""
    if q + 9 + 40 > size or data[q] != OP_CHUNK:
        return False
    ln = _u64(data, q + 1)
    c = q + 9
    start_t, end_t, usize = struct.unpack_from("<QQQ", data, c)
    comp_len = struct.unpack_from("<I", data, c + 28)[0]
    if start_t > end_t or usize > MAX_CHUNK_BYTES or comp_len > 4 or c + 32 + comp_len + 8 > size:
        return False
    if bytes(data[c + 32: c + 32 + comp_len]) not in (b"", b"zstd", b"lz4"):
        return False
    return _u64(data, c + 32 + comp_len) == ln - (32 + comp_len + 8)


def next_chunk_start(data, pos: int, size: int, summary: _Summary | None) -> int | None:
    """The next byte after `pos` where a chunk starts (from the chunk index, else by search)."""
    if summary is not None:
        later = [o for o in summary.chunk_offsets if o > pos]
        if later:
            return min(later)
        return summary.start - 13 if summary.start - 13 > pos else None
    q = pos
    while True:
        q = data.find(b"\x06", q + 1)
        if q < 0:
            return None
        if _plausible_chunk(data, q, size):
            return q


def read_summary(data, size: int, scan: McapScan) -> _Summary | None:
    """Footer + summary section, CRC-checked; None (with a problem noted when damaged) when absent."""
    end = size - len(MAGIC)
    if size < 2 * len(MAGIC) + _FOOTER_LEN or bytes(data[end:size]) != MAGIC:
        return None
    scan._tail_magic = True
    f = end - _FOOTER_LEN
    if data[f] != OP_FOOTER or _u64(data, f + 1) != 20:
        scan.problem(f"footer at byte {f} is damaged")
        return None
    summary_start, _offset_start, crc = struct.unpack_from("<QQI", data, f + 9)
    scan._footer = True
    if summary_start == 0:
        return None
    if not 8 < summary_start <= f or (crc and zlib.crc32(data[summary_start: f + 9 + 16]) != crc):
        scan.problem("summary section fails its CRC (index and statistics not trusted)")
        return None
    return _parse_summary(data, summary_start, f, scan)


def _parse_summary(data, start: int, stop: int, scan: McapScan) -> _Summary | None:
    s = _Summary(start, [], [], None)
    pos = start
    try:
        while pos < stop:
            op, ln = data[pos], _u64(data, pos + 1)
            rec = parse_record(op, bytes(data[pos + 9: pos + 9 + ln])) if op in KNOWN_OPS else None
            if op == OP_SCHEMA:
                scan.schemas[rec.id] = rec
            elif op == OP_CHANNEL:
                scan.channels[rec.id] = rec
            elif op == OP_CHUNK_INDEX:
                s.chunk_index.append(rec)
                s.chunk_offsets.append(rec.chunk_start_offset)
            elif op == OP_STATISTICS:
                s.expected = rec.message_count
            pos += 9 + ln
    except Exception as err:  # noqa: BLE001 - any parse failure: the summary is not used
        scan.problem(f"summary record at byte {pos} unreadable ({type(err).__name__})")
        return None
    return s


def is_fmlog_schema(schema_name: str) -> bool:
    """Is `schema_name` one fmlog writes (and so one verify parses every message of)?"""
    return schema_name.startswith(("fmlog.", "foxglove."))


def decode_payload(schema_name: str, payload: bytes):
    """Parse one message with its schema (fmlog.ArrayBundle / fmlog.Metrics / foxglove.*); raises if it does not parse."""
    from fmlog.record import foxglove as fx
    from fmlog.record import schema as own

    if schema_name == own.ARRAY_BUNDLE:
        return own.decode_bundle(payload)
    if schema_name == own.METRICS:
        return own.decode_metrics(payload)
    if schema_name.startswith("foxglove."):
        return fx.decode(schema_name, payload)
    raise ValueError(f"schema {schema_name!r} is not one fmlog writes")


class _Walk:
    """One linear pass over the data section (state shared by the record handlers)."""

    def __init__(self, data, size: int, scan: McapScan, topics, decode: bool):
        self.data, self.size, self.scan, self.topics, self.decode = data, size, scan, topics, decode
        self.last_chunk: dict | None = None  # channel id -> message count of the last good chunk
        self.indexed_lost: int | None = 0  # messages of the unreadable chunks, from their message indexes

    def messages(self, records) -> Iterator[tuple[str, object, object]]:
        scan, counts = self.scan, {}
        for op, r in records:
            if op == OP_SCHEMA:
                scan.schemas.setdefault(r.id, r)
            elif op == OP_CHANNEL:
                scan.channels.setdefault(r.id, r)
            else:
                ch = scan.channels.get(r.channel_id)
                sc = scan.schemas.get(ch.schema_id) if ch is not None else None
                if ch is None:
                    scan.problem(f"message on channel {r.channel_id}, whose channel record was lost")
                    continue
                name = sc.name if sc is not None else ""
                if self.decode and not self._decodes(name, r.data):
                    continue
                counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                scan.messages += 1
                scan._seqs.append(r.sequence)
                if self.topics is None or ch.topic in self.topics:
                    yield name, ch, r
        self.last_chunk = counts

    def _decodes(self, schema_name: str, payload: bytes) -> bool:
        if not is_fmlog_schema(schema_name):
            return True  # a schema fmlog does not write (a foreign recording): its chunk CRC is the check
        try:
            decode_payload(schema_name, payload)
            return True
        except Exception as err:  # noqa: BLE001 - an unparsable message is damage, whatever the error
            self.scan.problem(f"a {schema_name or 'schemaless'} message does not parse ({type(err).__name__})")
            return False

    def index(self, rec) -> None:
        """A message index must agree with the chunk before it."""
        if self.last_chunk is not None and self.last_chunk.get(rec.channel_id, 0) != len(rec.records):
            self.scan.problem(f"message index of channel {rec.channel_id} disagrees with its chunk")


def walk(path, topics=None, decode: bool = False, scan: McapScan | None = None) -> Iterator[tuple[str, object, object]]:
    """Yield (schema_name, channel, message) of every intact message (of `topics`), in file order.

    Fills `scan` (state, counts, problems). Never raises for damage; raises OSError if unreadable."""
    path = Path(path)
    scan = scan if scan is not None else McapScan(str(path))
    topics = None if topics is None else set(topics)
    size = path.stat().st_size
    if size == 0:
        scan.problem("empty file")
        scan.finish()
        return
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        summary = read_summary(data, size, scan)
        scan.expected = summary.expected if summary is not None else None
        if bytes(data[:8]) != MAGIC:
            scan.problem("does not start with the MCAP magic")
        yield from _walk_data(_Walk(data, size, scan, topics, decode), summary)
    scan.finish()


def _walk_data(w: _Walk, summary: _Summary | None) -> Iterator[tuple[str, object, object]]:
    data, size, scan = w.data, w.size, w.scan
    pos = len(MAGIC)
    while pos < size:
        op = data[pos]
        ln = _u64(data, pos + 1) if size - pos >= 9 else None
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
        except Exception as err:  # noqa: BLE001
            scan.problem(f"record of opcode {op} at byte {pos} unreadable ({type(err).__name__})")
            rec = None
        if op == OP_CHUNK:
            yield from _chunk(w, rec, pos)
        elif rec is None:
            w.last_chunk = None
        elif op == OP_MESSAGE_INDEX:
            w.index(rec)
        elif op == OP_HEADER:
            scan.library = rec.library
        elif op == OP_METADATA:
            scan.metadata.setdefault(rec.name, dict(rec.metadata))
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            yield from w.messages([(op, rec)])
        elif op == OP_DATA_END:
            _data_end(scan, data, pos, rec, summary)
            return
        pos += 9 + ln
    scan._torn = True
    scan.problem(f"the file ends at byte {size} before its summary (no data-end record)", damaged=False)


def _chunk(w: _Walk, rec, pos: int):
    w.scan.chunks += 1
    try:
        records = chunk_records(rec) if rec is not None else None
    except Exception as err:  # noqa: BLE001 - any failure to decode the chunk loses the chunk
        w.scan.problem(f"chunk at byte {pos} unreadable ({type(err).__name__}: {str(err)[:80]})")
        records = None
    if records is None:
        w.scan.bad_chunks += 1
        w.last_chunk = None
        return
    yield from w.messages(records)


def _torn_tail(scan: McapScan, pos: int, size: int, op: int, ln) -> None:
    scan.lost_bytes = size - pos
    if scan._footer:
        scan.problem(f"damaged record at byte {pos} of {size} before the summary")
        return
    scan._torn = True
    if ln is not None and op not in KNOWN_OPS:
        scan.problem(f"garbage from byte {pos} to the end ({size - pos} bytes)")
    else:
        scan.problem(f"the file is cut at byte {size} inside a record starting at byte {pos}", damaged=False)


def _data_end(scan: McapScan, data, pos: int, rec, summary: _Summary | None) -> None:
    scan._data_end = True
    if rec.data_section_crc and zlib.crc32(data[:pos]) != rec.data_section_crc:
        scan.problem("data section fails its CRC")
    garbage = _after_closing_magic(data, pos + 9 + _u64(data, pos + 1), len(data)) if not scan._footer else None
    if garbage:
        scan.problem(f"{garbage[1]:,} bytes after the closing magic at byte {garbage[0]:,} (the file ends there)")
    elif not scan._footer and scan._tail_magic:
        scan.problem("the summary or footer after the data section is damaged")
    elif not scan._footer:
        scan._torn = True
        scan.problem("the summary and footer after the data are missing", damaged=False)
    elif summary is None and scan.expected is None and _u64(data, pos + 1) == 4:
        pass  # a file written without a summary: nothing more to check
    elif summary is not None and summary.start != pos + 13:
        scan.problem("the footer's summary offset does not follow the data section")


def _after_closing_magic(data, pos: int, size: int) -> tuple[int, int] | None:
    """(end of the file's own closing magic, bytes after it) when the records after the data section
    run through a footer and the closing magic with bytes left over, else None."""
    while pos + 9 <= size:
        op, ln = data[pos], _u64(data, pos + 1)
        if op not in KNOWN_OPS or pos + 9 + ln > size:
            return None
        pos += 9 + ln
        if op == OP_FOOTER:
            end = pos + len(MAGIC)
            return (end, size - end) if bytes(data[pos:end]) == MAGIC and end < size else None
    return None
