"""Struct-level parsers of the six MCAP records every read touches most (channel, message, chunk,
message index, chunk index, statistics): the same `mcap.records` objects the library's stream reader builds,
from one `struct.unpack_from` per fixed-size run of fields instead of one Python call per field.

A paper-size dataset's summary holds tens of thousands of channel and chunk-index records (one
channel per topic and problem); parsed through `mcap.data_stream` they were most of the time
`fmlog dataset` took. Every parser is strict like the library's: it raises `ValueError` when the
content is short, a length field overruns it, or bytes are left over, so the integrity walk still
treats such a record as damage. `tests/record/test_mcap_records.py` checks each against the
library record for record on real recordings and on every truncation of them.
"""

from __future__ import annotations

import struct

from mcap import records as R

_MESSAGE = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time
_CHUNK = struct.Struct("<QQQII")  # start, end, uncompressed_size, uncompressed_crc, compression length
_CHUNK_INDEX = struct.Struct("<QQQQI")  # start, end, chunk_start_offset, chunk_length, offsets length
_U16_U32 = struct.Struct("<HI")
_CHANNEL_HEAD = struct.Struct("<HHI")  # id, schema_id, topic length
_STATISTICS = struct.Struct("<QHIIIIQQI")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_QQ = struct.Struct("<QQ")
_HQ = struct.Struct("<HQ")


def _need(content, end: int, what: str) -> None:
    if end > len(content):
        raise ValueError(f"{what} runs past the record's end ({end} > {len(content)} bytes)")


def _string(content, pos: int, what: str) -> tuple[str, int]:
    """A uint32-length-prefixed UTF-8 string at pos -> (text, position after it)."""
    _need(content, pos + 4, what)
    (n,) = _U32.unpack_from(content, pos)
    _need(content, pos + 4 + n, what)
    return str(content[pos + 4: pos + 4 + n], "utf-8"), pos + 4 + n


def _done(content, pos: int, what: str) -> None:
    if pos != len(content):
        raise ValueError(f"{what} record has {len(content) - pos} unread bytes")


def message(content) -> R.Message:
    if len(content) < _MESSAGE.size:
        raise ValueError(f"message record of {len(content)} bytes; its header alone is {_MESSAGE.size}")
    channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(content, 0)
    return R.Message(channel_id=channel_id, log_time=log_time, data=bytes(content[_MESSAGE.size:]),
                     publish_time=publish_time, sequence=sequence)


def channel(content) -> R.Channel:
    size = len(content)
    try:
        cid, schema_id, n = _CHANNEL_HEAD.unpack_from(content, 0)
        pos = 8 + n
        (m,) = _U32.unpack_from(content, pos)
        topic = str(content[8: pos], "utf-8")
        encoding = str(content[pos + 4: pos + 4 + m], "utf-8")
        pos += 4 + m
        (k,) = _U32.unpack_from(content, pos)
        pos += 4
        end = pos + k
        meta: dict[str, str] = {}
        while pos < end:
            (a,) = _U32.unpack_from(content, pos)
            (b,) = _U32.unpack_from(content, pos + 4 + a)
            meta[str(content[pos + 4: pos + 4 + a], "utf-8")] = str(content[pos + 8 + a: pos + 8 + a + b], "utf-8")
            pos += 8 + a + b
    except struct.error as err:
        raise ValueError(f"channel record of {size} bytes is short ({err})") from None
    if pos != end or end > size:
        raise ValueError("channel record: a length field overruns the record")
    _done(content, pos, "channel")
    return R.Channel(id=cid, topic=topic, message_encoding=encoding, metadata=meta, schema_id=schema_id)


def statistics(content) -> R.Statistics:
    _need(content, _STATISTICS.size, "statistics header")
    count, schemas, channels, attachments, metas, chunks, start, end, n = _STATISTICS.unpack_from(content, 0)
    pos = _STATISTICS.size
    _need(content, pos + n, "statistics channel counts")
    if n % 10:
        raise ValueError(f"statistics channel counts of {n} bytes; a multiple of 10 expected")
    counts = dict(_HQ.iter_unpack(content[pos: pos + n])) if n else {}
    _done(content, pos + n, "statistics")
    return R.Statistics(attachment_count=attachments, channel_count=channels, channel_message_counts=counts,
                        chunk_count=chunks, message_count=count, message_end_time=end, message_start_time=start,
                        metadata_count=metas, schema_count=schemas)


def chunk(content) -> R.Chunk:
    _need(content, _CHUNK.size, "chunk header")
    start, end, usize, crc, clen = _CHUNK.unpack_from(content, 0)
    pos = _CHUNK.size
    _need(content, pos + clen + 8, "chunk compression")
    compression = str(content[pos: pos + clen], "utf-8")
    pos += clen
    (n,) = _U64.unpack_from(content, pos)
    pos += 8
    _need(content, pos + n, "chunk records")
    data = bytes(content[pos: pos + n])
    _done(content, pos + n, "chunk")
    return R.Chunk(compression=compression, data=data, message_end_time=end, message_start_time=start,
                   uncompressed_crc=crc, uncompressed_size=usize)


def message_index(content) -> R.MessageIndex:
    _need(content, 6, "message index header")
    cid, n = _U16_U32.unpack_from(content, 0)
    _need(content, 6 + n, "message index entries")
    if n % 16:
        raise ValueError(f"message index entries of {n} bytes; a multiple of 16 expected")
    entries = list(_QQ.iter_unpack(content[6: 6 + n])) if n else []
    _done(content, 6 + n, "message index")
    return R.MessageIndex(cid, entries)


def chunk_index(content) -> R.ChunkIndex:
    _need(content, _CHUNK_INDEX.size, "chunk index header")
    start, end, offset, length, n = _CHUNK_INDEX.unpack_from(content, 0)
    pos = _CHUNK_INDEX.size
    _need(content, pos + n, "chunk index offsets")
    if n % 10:
        raise ValueError(f"chunk index offsets of {n} bytes; a multiple of 10 expected")
    offsets = dict(_HQ.iter_unpack(content[pos: pos + n])) if n else {}
    pos += n
    _need(content, pos + 8, "chunk index message index length")
    (mi_len,) = _U64.unpack_from(content, pos)
    compression, pos = _string(content, pos + 8, "chunk index compression")
    _need(content, pos + 16, "chunk index sizes")
    csize, usize = _QQ.unpack_from(content, pos)
    _done(content, pos + 16, "chunk index")
    return R.ChunkIndex(message_index_offsets=offsets, chunk_start_offset=offset, chunk_length=length,
                        compression=compression, compressed_size=csize, message_end_time=end,
                        message_index_length=mi_len, message_start_time=start, uncompressed_size=usize)
