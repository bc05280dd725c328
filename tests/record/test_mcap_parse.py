"""The integrity walk's record parser (`mcap_parse.parse_record`: mcap's record classes, read strictly)
against the mcap library's own reading.

Every record of a real recording (the summary's and every chunk's) parses to the object the
library's `Record.read` builds; every truncation and every one-byte extension of them raises
ValueError (the library's own stream returns short reads without complaint), so the integrity walk
keeps calling such records damage.
"""

import io
import struct

import pytest
from mcap import records as R
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode

from fmlog.record.mcap_parse import chunk_records, parse_record

CLASSES = {Opcode.CHANNEL: R.Channel, Opcode.MESSAGE: R.Message, Opcode.CHUNK: R.Chunk,
           Opcode.MESSAGE_INDEX: R.MessageIndex, Opcode.CHUNK_INDEX: R.ChunkIndex, Opcode.STATISTICS: R.Statistics}


def _records(data: bytes):
    """(op, content) of every top-level record of an MCAP file, and of every record inside its chunks."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, ln = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        content = data[pos + 9: pos + 9 + ln]
        out.append((op, content))
        if op == Opcode.CHUNK:
            inner = chunk_records(_library(op, content))  # decompressed + CRC-checked
            out.extend((o, _content_of(r)) for r in inner for o, cls in CLASSES.items() if type(r) is cls)
        pos += 9 + ln
    return out


def _content_of(record) -> bytes:
    from mcap.data_stream import RecordBuilder

    b = RecordBuilder()
    record.write(b)
    raw = b.end()
    return raw[9:]


def _library(op, content):
    cls = CLASSES[op]
    stream = ReadDataStream(io.BytesIO(content))
    rec = cls.read(stream, len(content)) if op == Opcode.MESSAGE else cls.read(stream)
    assert stream.count == len(content)
    return rec


def test_every_record_of_a_recording_parses_as_the_library_parses_it(small_run):
    mcap_path, _ = small_run
    seen = {}
    for op, content in _records(mcap_path.read_bytes()):
        if op not in CLASSES:
            continue
        got = parse_record(op, content)
        assert got == _library(op, content), f"opcode {op}"
        seen[op] = seen.get(op, 0) + 1
    assert set(seen) == set(CLASSES), f"the recording lacks some record kinds: {seen}"
    assert seen[Opcode.MESSAGE] > 30 and seen[Opcode.CHANNEL] > 5


def test_short_or_long_records_raise(small_run):
    mcap_path, _ = small_run
    firsts = {}
    for op, content in _records(mcap_path.read_bytes()):
        if op in CLASSES and op != Opcode.MESSAGE and op not in firsts and len(content) > 20:
            firsts[op] = content
    assert set(firsts) == set(CLASSES) - {Opcode.MESSAGE}
    for op, content in firsts.items():
        cuts = sorted(set(range(0, min(len(content), 64))) | {len(content) - 1, len(content) // 2})
        for cut in cuts:
            with pytest.raises(ValueError):
                parse_record(op, content[:cut])
        with pytest.raises(ValueError):
            parse_record(op, content + b"\x00")
    with pytest.raises(ValueError):
        parse_record(Opcode.MESSAGE, b"\x00" * 21)
