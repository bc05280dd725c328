"""The struct-level record parsers (fmlog.record.mcap_records) against the mcap library's own reader.

Every record of a real recording (the summary's and every chunk's) parses to the object the
library's `Record.read` builds; every truncation and every one-byte extension of them raises
ValueError, as the library's strict read does (so the integrity walk keeps calling them damage).
"""

import io
import struct

import pytest
from mcap import records as R
from mcap.data_stream import ReadDataStream

from fmlog.record import mcap_records as fast
from fmlog.record.mcap_check import (OP_CHANNEL, OP_CHUNK, OP_CHUNK_INDEX, OP_MESSAGE, OP_MESSAGE_INDEX,
                                     OP_STATISTICS, chunk_records)

PARSERS = {OP_CHANNEL: (fast.channel, R.Channel), OP_MESSAGE: (fast.message, R.Message),
           OP_CHUNK: (fast.chunk, R.Chunk), OP_MESSAGE_INDEX: (fast.message_index, R.MessageIndex),
           OP_CHUNK_INDEX: (fast.chunk_index, R.ChunkIndex), OP_STATISTICS: (fast.statistics, R.Statistics)}


def _records(data: bytes):
    """(op, content) of every top-level record of an MCAP file, and of every record inside its chunks."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, ln = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        content = data[pos + 9: pos + 9 + ln]
        out.append((op, content))
        if op == OP_CHUNK:
            raw = chunk_records(_library(op, content))  # decompressed + CRC-checked
            out.extend((o, _content_of(r)) for o, r in raw if o in PARSERS)
        pos += 9 + ln
    return out


def _content_of(record) -> bytes:
    from mcap.data_stream import RecordBuilder

    b = RecordBuilder()
    record.write(b)
    raw = b.end()
    return raw[9:]


def _library(op, content):
    cls = PARSERS[op][1]
    stream = ReadDataStream(io.BytesIO(content))
    rec = cls.read(stream, len(content)) if op == OP_MESSAGE else cls.read(stream)
    assert stream.count == len(content)
    return rec


def test_every_record_of_a_recording_parses_as_the_library_parses_it(small_run):
    mcap_path, _ = small_run
    seen = {}
    for op, content in _records(mcap_path.read_bytes()):
        if op not in PARSERS:
            continue
        got = PARSERS[op][0](content)
        assert got == _library(op, content), f"opcode {op}"
        seen[op] = seen.get(op, 0) + 1
    assert set(seen) == set(PARSERS), f"the recording lacks some record kinds: {seen}"
    assert seen[OP_MESSAGE] > 30 and seen[OP_CHANNEL] > 5


def test_short_or_long_records_raise(small_run):
    mcap_path, _ = small_run
    firsts = {}
    for op, content in _records(mcap_path.read_bytes()):
        if op in PARSERS and op != OP_MESSAGE and op not in firsts and len(content) > 20:
            firsts[op] = content
    assert set(firsts) == set(PARSERS) - {OP_MESSAGE}
    for op, content in firsts.items():
        parse = PARSERS[op][0]
        cuts = sorted(set(range(0, min(len(content), 64))) | {len(content) - 1, len(content) // 2})
        for cut in cuts:
            with pytest.raises(ValueError):
                parse(content[:cut])
        with pytest.raises(ValueError):
            parse(content + b"\x00")
    with pytest.raises(ValueError):
        fast.message(b"\x00" * 21)
