"""One MCAP record, chunk, footer or summary read trusting nothing: the parsing under the integrity walk.

`parse_record` reads a record's content by its mcap.records class through a stream that raises on a
short read; `decompressed` decompresses a chunk with a cap (its declared size credible for its
compressed length, never more than that out) and checks its CRC; `chunk_records` splits it with
mcap's `breakup_chunk` after a framing check; `next_chunk_start` resynchronises after damage;
`read_footer` / `summary_checks_out` / `read_summary` read the summary section only when its CRC
holds. `McapScan` is the verdict they fill in (the walk in `fmlog.record.mcap_check` uses them).
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field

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
class Summary:
    start: int
    chunk_offsets: list
    chunk_index: list
    expected: int | None


def u64(data, pos: int) -> int:
    """The little-endian uint64 at `pos` (a record's length after its opcode byte)."""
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
        op, ln = raw[pos], u64(raw, pos + 1)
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
    ln = u64(data, q + 1)
    c = q + 9
    start_t, end_t, usize = struct.unpack_from("<QQQ", data, c)
    comp_len = struct.unpack_from("<I", data, c + 28)[0]
    if start_t > end_t or usize > MAX_CHUNK_BYTES or comp_len > 4 or c + 32 + comp_len + 8 > size:
        return False
    if bytes(data[c + 32: c + 32 + comp_len]) not in (b"", b"zstd", b"lz4"):
        return False
    return u64(data, c + 32 + comp_len) == ln - (32 + comp_len + 8)


def next_chunk_start(data, pos: int, size: int, summary: Summary | None) -> int | None:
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
        if data[f] != Opcode.FOOTER or u64(data, f + 1) != _FOOTER_LEN - 9:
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


def read_summary(data, size: int, scan: McapScan) -> Summary | None:
    """Footer + summary section, CRC-checked, its records read by mcap's StreamReader; None (with a
    problem noted when damaged) when absent."""
    footer = read_footer(data, size, scan)
    if footer is None or footer.summary_start == 0:
        return None
    if not summary_checks_out(data, size, footer):
        scan.problem("summary section fails its CRC (index and statistics not trusted)")
        return None
    s = Summary(footer.summary_start, [], [], None)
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
