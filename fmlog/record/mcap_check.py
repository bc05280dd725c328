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

from mcap import records as R
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC as MAGIC

KNOWN_OPS = frozenset(Opcode)
CHUNK_OPS = {Opcode.SCHEMA: R.Schema, Opcode.CHANNEL: R.Channel, Opcode.MESSAGE: R.Message}  # all a chunk may hold
FMLOG_LIBRARIES = ("fmlog.record", "fmlog.record.salvage")
MAX_CHUNK_BYTES = 256 << 20  # an uncompressed chunk larger than this is damage (fmlog's are 64 KiB, one message
# larger than that has a chunk of its own: the largest, a paper dataset problem's clouds and images, is a few MiB)
MAX_RATIO = 1_100  # largest uncompressed/compressed of an honest chunk (zstd and lz4 top out near 255:1 on real data,
# ~1,000:1 on long runs of one byte); a larger declared size is a bomb or a damaged size field
RATIO_FREE_BYTES = 16 << 20  # a chunk declaring at most this many bytes is decompressed whatever its ratio
_FOOTER_LEN = 1 + 8 + 20
_CLASSES = {Opcode.HEADER: R.Header, Opcode.FOOTER: R.Footer, Opcode.SCHEMA: R.Schema, Opcode.CHANNEL: R.Channel,
            Opcode.MESSAGE: R.Message, Opcode.CHUNK: R.Chunk, Opcode.MESSAGE_INDEX: R.MessageIndex,
            Opcode.CHUNK_INDEX: R.ChunkIndex, Opcode.ATTACHMENT: R.Attachment,
            Opcode.ATTACHMENT_INDEX: R.AttachmentIndex, Opcode.STATISTICS: R.Statistics,
            Opcode.METADATA: R.Metadata, Opcode.METADATA_INDEX: R.MetadataIndex,
            Opcode.SUMMARY_OFFSET: R.SummaryOffset, Opcode.DATA_END: R.DataEnd}


@dataclass
class McapScan:
    """What a walk found in one file (see the module docstring). The fields after `metadata` are the
    walk's evidence, from which `finish` decides the state and the lost count."""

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
    damaged: bool = False  # something inside the file is not what it claims
    torn: bool = False  # the file ends inside its data section or before its summary
    data_end: bool = False  # the data-end record was reached (or, reading by the index, all of the data is known)
    footer: bool = False
    tail_magic: bool = False
    sequences: list = field(default_factory=list)  # the writer's sequence numbers of the readable messages

    def problem(self, text: str, damaged: bool = True) -> None:
        self.damaged |= damaged
        if len(self.problems) < 20:
            self.problems.append(text)

    def finish(self) -> None:
        """Decide the state and the lost count from what the walk saw."""
        complete = self.footer and not self.damaged and not self.torn
        if str(self.path).endswith(".part"):
            self.state = "unfinished"
        elif complete:
            self.state = "complete"
        elif self.damaged:
            self.state = "corrupt"
        else:
            self.state = "truncated"
        gaps = self._sequence_gaps()
        self.lost_at_least = max(gaps or 0, self.bad_chunks and 1)
        if self.expected is not None:
            self.lost = max(self.expected - self.messages, 0)
        elif gaps is not None and self.data_end:
            self.lost = gaps
        elif self.data_end and not self.bad_chunks:
            self.lost = 0
        else:
            self.lost = None
        if self.state == "complete" and self.lost:
            self.state = "corrupt"

    def _sequence_gaps(self) -> int | None:
        """Messages missing between the first and the last readable one, by the writer's sequence numbers."""
        if self.library not in FMLOG_LIBRARIES or self.library == "fmlog.record.salvage" or not self.sequences:
            return None
        seqs = self.sequences
        if len(set(seqs)) != len(seqs):
            return None
        return max(seqs) + 1 - len(seqs)


@dataclass
class _Summary:
    start: int
    chunk_offsets: list
    chunk_index: list
    expected: int | None


def _u64(data, pos: int) -> int:
    return struct.unpack_from("<Q", data, pos)[0]


class _ExactStream(ReadDataStream):
    """mcap's ReadDataStream, except that a short read raises (the library's returns the bytes there are)."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise ValueError(f"a field of {length} bytes runs past the record's end ({len(data)} left)")
        return data


def parse_record(op: int, content: bytes):
    """One record's content -> the mcap record object its class reads; raises ValueError on any
    inconsistency (an unknown opcode, a field running past the content, bytes left over)."""
    cls = _CLASSES.get(op)
    if cls is None:
        raise ValueError(f"opcode {op:#04x} is not an MCAP record")
    stream = _ExactStream(io.BytesIO(content))
    try:
        record = cls.read(stream, len(content)) if op == Opcode.MESSAGE else cls.read(stream)
    except (McapError, struct.error) as err:
        raise ValueError(f"{cls.__name__} record of {len(content)} bytes is short ({err})") from None
    if stream.count != len(content):
        raise ValueError(f"{cls.__name__} record has {len(content) - stream.count} unread bytes")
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


def _chunk_framing(raw: bytes) -> list[int]:
    """The opcodes of a decompressed chunk's records, in order; raises ValueError where a record header
    is torn, a length overruns the chunk, or an opcode is not one a chunk may hold (`breakup_chunk`
    trusts the lengths and skips unknown opcodes: a zero-filled chunk would read as empty)."""
    ops, pos, size = [], 0, len(raw)
    while pos < size:
        if size - pos < 9:
            raise ValueError("torn record at the end of the chunk")
        op, ln = raw[pos], _u64(raw, pos + 1)
        if pos + 9 + ln > size:
            raise ValueError(f"record at chunk byte {pos} overruns the chunk")
        if op not in CHUNK_OPS:
            raise ValueError(f"record of opcode {op:#04x} at chunk byte {pos}; a chunk holds schemas, channels and "
                             "messages only")
        ops.append(op)
        pos += 9 + ln
    return ops


def chunk_records(chunk) -> list:
    """One chunk's records (schemas, channels, messages), by mcap's `breakup_chunk`, which checks the CRC.

    The chunk is decompressed first by `decompressed` (capped: `breakup_chunk` decompresses whatever a
    frame declares, so a bomb would cost its full size), and its framing is checked (`_chunk_framing`);
    every record must then be the one its header announced."""
    raw = decompressed(chunk)
    ops = _chunk_framing(raw)
    plain = R.Chunk(compression="", data=raw, message_start_time=chunk.message_start_time,
                    message_end_time=chunk.message_end_time, uncompressed_crc=chunk.uncompressed_crc,
                    uncompressed_size=len(raw))
    try:
        records = breakup_chunk(plain, validate_crc=True)
    except ValueError as err:  # mcap's CRCValidationError is one
        raise ValueError("CRC mismatch" if "crc" in str(err).lower() else str(err)) from None
    except (McapError, struct.error) as err:
        raise ValueError(f"a record does not parse ({err})") from None
    if len(records) != len(ops) or any(type(r) is not CHUNK_OPS[op] for op, r in zip(ops, records)):
        raise ValueError("a record's length disagrees with its content")
    return records


def _plausible_chunk(data, q: int, size: int) -> bool:
    """Does a chunk record (opcode, length, header fields) start at byte q? (The resync's test.)"""
    if q + 9 + 40 > size or data[q] != Opcode.CHUNK:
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
        q = data.find(bytes([Opcode.CHUNK]), q + 1)
        if q < 0:
            return None
        if _plausible_chunk(data, q, size):
            return q


def read_footer(data, size: int, scan: McapScan):
    """The footer record (mcap's Footer) before the closing magic, or None (a problem noted when the
    closing magic is there and the footer is damaged)."""
    end = size - len(MAGIC)
    if size < 2 * len(MAGIC) + _FOOTER_LEN or bytes(data[end:size]) != MAGIC:
        return None
    scan.tail_magic = True
    f = end - _FOOTER_LEN
    try:
        if data[f] != Opcode.FOOTER or _u64(data, f + 1) != _FOOTER_LEN - 9:
            raise ValueError("not a footer record")
        footer = parse_record(Opcode.FOOTER, bytes(data[f + 9: end]))
    except ValueError:
        scan.problem(f"footer at byte {f} is damaged")
        return None
    scan.footer = True
    return footer


def summary_checks_out(data, size: int, footer) -> bool:
    """Does the summary section the footer points to pass the footer's CRC (when it has one)?"""
    f = size - len(MAGIC) - _FOOTER_LEN
    start = footer.summary_start
    return 8 < start <= f and (not footer.summary_crc or zlib.crc32(data[start: f + 9 + 16]) == footer.summary_crc)


def read_summary(data, size: int, scan: McapScan) -> _Summary | None:
    """Footer + summary section, CRC-checked, its records read by mcap's StreamReader; None (with a
    problem noted when damaged) when absent."""
    footer = read_footer(data, size, scan)
    if footer is None or footer.summary_start == 0:
        return None
    if not summary_checks_out(data, size, footer):
        scan.problem("summary section fails its CRC (index and statistics not trusted)")
        return None
    s = _Summary(footer.summary_start, [], [], None)
    try:
        for rec in StreamReader(io.BytesIO(bytes(data[s.start:size])), skip_magic=True).records:
            if isinstance(rec, R.Schema):
                scan.schemas[rec.id] = rec
            elif isinstance(rec, R.Channel):
                scan.channels[rec.id] = rec
            elif isinstance(rec, R.ChunkIndex):
                s.chunk_index.append(rec)
                s.chunk_offsets.append(rec.chunk_start_offset)
            elif isinstance(rec, R.Statistics):
                s.expected = rec.message_count
    except Exception as err:  # noqa: BLE001 - any parse failure: the summary is not used
        scan.problem(f"summary section at byte {s.start} unreadable ({type(err).__name__})")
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
    """One pass over the data section or over the indexed chunks (state shared by the record handlers)."""

    def __init__(self, data, size: int, scan: McapScan, topics, decode: bool):
        self.data, self.size, self.scan, self.topics, self.decode = data, size, scan, topics, decode
        self.last_chunk: dict | None = None  # channel id -> message count of the last good chunk
        self.indexed_lost: int | None = 0  # messages of the unreadable chunks, from their message indexes

    def messages(self, records) -> Iterator[tuple[str, object, object]]:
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
                name = sc.name if sc is not None else ""
                if self.decode and not self._decodes(name, r.data):
                    continue
                counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                scan.messages += 1
                scan.sequences.append(r.sequence)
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

    def record_at(self, op: int, pos: int):
        """The record of opcode `op` said to start at byte `pos`, or None where it is not there whole."""
        data, size = self.data, self.size
        if pos + 9 > size or data[pos] != op or pos + 9 + _u64(data, pos + 1) > size:
            return None
        try:
            return parse_record(op, bytes(data[pos + 9: pos + 9 + _u64(data, pos + 1)]))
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


def walk(path, topics=None, decode: bool = False, scan: McapScan | None = None) -> Iterator[tuple[str, object, object]]:
    """Yield (schema_name, channel, message) of every intact message (of `topics`), in file order.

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


def walk_indexed(path, topics, scan: McapScan | None = None) -> Iterator[tuple[str, object, object]]:
    """The readers' walk of a file mcap's own reader could not read: with an intact summary only the
    chunks holding `topics` (from the chunk index) are read, each checked, and the messages of an
    unreadable one counted from its message indexes; without one, the full `walk`."""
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
        w = _Walk(data, size, scan, topics, False)
        if indexed:
            yield from _indexed_chunks(w, summary)
        else:
            yield from _walk_data(w, summary)
            scan.expected = summary.expected if summary is not None else None
    scan.finish()
    if indexed:
        scan.lost = w.indexed_lost


def _indexed_chunks(w: _Walk, summary: _Summary):
    scan = w.scan
    wanted = {cid for cid, ch in scan.channels.items() if ch.topic in w.topics}
    scan.data_end = True
    for ci in sorted(summary.chunk_index, key=lambda c: c.chunk_start_offset):
        if not wanted.intersection(ci.message_index_offsets):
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


def _walk_data(w: _Walk, summary: _Summary | None) -> Iterator[tuple[str, object, object]]:
    """The data section record by record; at a damaged record header, resume at the next chunk."""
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


def _data_end(scan: McapScan, data, pos: int, rec, summary: _Summary | None) -> None:
    scan.data_end = True
    if rec.data_section_crc and zlib.crc32(data[:pos]) != rec.data_section_crc:
        scan.problem("data section fails its CRC")
    garbage = _after_closing_magic(data, pos + 9 + _u64(data, pos + 1), len(data)) if not scan.footer else None
    if garbage:
        scan.problem(f"{garbage[1]:,} bytes after the closing magic at byte {garbage[0]:,} (the file ends there)")
    elif not scan.footer and scan.tail_magic:
        scan.problem("the summary or footer after the data section is damaged")
    elif not scan.footer:
        scan.torn = True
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
        if op == Opcode.FOOTER:
            end = pos + len(MAGIC)
            return (end, size - end) if bytes(data[pos:end]) == MAGIC and end < size else None
    return None
