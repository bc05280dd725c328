"""Issue 24's recording-integrity cases, one row each (the issue-24 helper grows the bad-input table
for the others): decompression bombs in MCAP chunks, trailing garbage, a foreign but valid MCAP.

The bomb files are made here by a small generator (no binary fixtures): a real chunk record whose
declared uncompressed size, or whose compressed payload, would make a reader allocate far more than
the file holds. Each must read as corrupt, within bounded time and memory (measured in a child
process: its peak RSS, not the parent's)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import zlib

import pytest

from fmlog.record.repair import EXIT_CORRUPT, EXIT_OK, exit_code, verify

MAGIC = b"\x89MCAP0\r\n"


def _record(op: int, build) -> bytes:
    from mcap.data_stream import RecordBuilder

    b = RecordBuilder()
    build(b)
    return bytes(b.end())


def _file_with_chunk(compression: str, payload: bytes, declared: int, crc: int = 0) -> bytes:
    """MAGIC, Header, one Chunk record (as given), DataEnd, Footer, MAGIC."""
    from mcap.records import Chunk, DataEnd, Footer, Header

    out = io.BytesIO()
    out.write(MAGIC)
    for rec in (Header(profile="fmlog", library="fmlog.record"),
                Chunk(message_start_time=0, message_end_time=0, uncompressed_size=declared, uncompressed_crc=crc,
                      compression=compression, data=payload),
                DataEnd(data_section_crc=0), Footer(summary_start=0, summary_offset_start=0, summary_crc=0)):
        out.write(_record(0, rec.write))
    out.write(MAGIC)
    return out.getvalue()


def _compressed_zeros(compression: str, n_mib: int) -> bytes:
    """n_mib MiB of zeros as one lz4 / zstd frame, compressed 1 MiB at a time (never held whole)."""
    import lz4.frame
    import zstandard

    mib = bytes(1 << 20)
    if compression == "lz4":
        c = lz4.frame.LZ4FrameCompressor()
        return c.begin() + b"".join(c.compress(mib) for _ in range(n_mib)) + c.flush()
    c = zstandard.ZstdCompressor(write_content_size=True).compressobj(size=n_mib << 20)  # the frame says its size
    return b"".join(c.compress(mib) for _ in range(n_mib)) + c.flush()


def _crc_of_zeros(n_mib: int) -> int:
    crc, mib = 0, bytes(1 << 20)
    for _ in range(n_mib):
        crc = zlib.crc32(mib, crc)
    return crc


@pytest.fixture(scope="module")
def bombs(tmp_path_factory) -> dict:
    tmp_path = tmp_path_factory.mktemp("bombs")
    lz4_zeros, zstd_zeros = _compressed_zeros("lz4", 1024), _compressed_zeros("zstd", 1024)  # 1 GiB each
    cases = {
        # a consistent 1 GiB chunk (declared size, frame and CRC agree): over the size limit, refused before
        # any decompression (it was decompressed whole and read as complete)
        "lz4-declared-huge": _file_with_chunk("lz4", lz4_zeros, 1 << 30, _crc_of_zeros(1024)),
        "zstd-declared-huge": _file_with_chunk("zstd", zstd_zeros, 1 << 30, _crc_of_zeros(1024)),
        # declared size small and honest-looking, payload expands to 1 GiB: the capped decompressor stops
        "lz4-expands": _file_with_chunk("lz4", lz4_zeros, 64 << 10),
        "zstd-expands": _file_with_chunk("zstd", zstd_zeros, 64 << 10),
        # declared 200 MiB (within the limit) from a few hundred KB: over the credible ratio
        "zstd-ratio": _file_with_chunk("zstd", zstd_zeros[:1000], 200 << 20),
        # 1.1 MB zero-filled uncompressed chunk with its true CRC: records of opcode 0, refused at once
        "zero-filled": _file_with_chunk("", bytes(1_100_000), 1_100_000, zlib.crc32(bytes(1_100_000))),
    }
    paths = {}
    for name, data in cases.items():
        paths[name] = tmp_path / f"{name}.mcap"
        paths[name].write_bytes(data)
    return paths


_CHILD = """
import json, resource, sys, time
t0 = time.process_time()
from fmlog.record.repair import verify
states = [verify(p)[0] for p in sys.argv[1:]]
def peak_rss_mb():
    # VmHWM: this process's own peak (ru_maxrss keeps the forking parent's peak across exec on Linux,
    # so a child of a large pytest process would report the parent's size)
    try:
        with open("/proc/self/status") as f:
            return next(int(l.split()[1]) for l in f if l.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"states": [s.state for s in states], "problems": [s.problems[:1] for s in states],
                  "cpu_s": time.process_time() - t0, "rss_mb": peak_rss_mb()}))
"""


@pytest.mark.parametrize("case", ["lz4-declared-huge", "zstd-declared-huge", "lz4-expands", "zstd-expands",
                                  "zstd-ratio", "zero-filled"])
def test_a_decompression_bomb_reads_corrupt_in_bounded_time_and_memory(bombs, case):
    path = bombs[case]
    assert path.stat().st_size < 6 << 20  # a small file ...
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["states"] == ["corrupt"], got  # ... never complete
    assert got["cpu_s"] < 10, got  # ... read in bounded time
    assert got["rss_mb"] < 600, got  # ... and bounded memory (the interpreter with fmlog and mcap is ~150 MB)


def test_trailing_garbage_after_an_mcap_reads_corrupt(small_run, tmp_path):
    src, _ = small_run
    bad = tmp_path / "run.mcap"
    bad.write_bytes(src.read_bytes() + b"garbage after the closing magic" * 10)
    (state,) = verify(bad)
    assert state.state == "corrupt" and exit_code([state]) == EXIT_CORRUPT, state.describe()


def test_a_foreign_valid_mcap_reads_complete_never_lost(tmp_path):
    """An MCAP written by another tool (mcap's own writer, its own profile and topics) is a recording,
    only not fmlog's: complete, all its messages read, none lost."""
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros1", library="some-other-tool")
        sid = w.register_schema("std_msgs/String", "ros1msg", b"string data")
        cid = w.register_channel("/chatter", "ros1", sid)
        for i in range(100):
            w.add_message(cid, log_time=i, data=b"\x05\x00\x00\x00hello", publish_time=i, sequence=7 * i)
        w.finish()
    (state,) = verify(path)
    assert state.state == "complete" and exit_code([state]) == EXIT_OK, state.describe()
    assert state.readable == 100 and state.lost == 0, state.describe()
