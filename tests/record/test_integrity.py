"""Issue 18 defects 2-8 (recordings) and the fuzz test: verify decodes, salvage keeps every intact chunk.

The truth each test compares against comes from the intact file read with the `mcap` library's
own reader (chunk index + messages), not from fmlog's walker.
"""

import shutil
import warnings

import numpy as np
import pytest

from fmlog.cli import main
from fmlog.errors import RecordingError
from fmlog.record.read import read_arrays, read_metrics
from fmlog.record.repair import EXIT_CORRUPT, EXIT_OK, EXIT_TRUNCATED, salvage, scan_file, verify


def _chunks_truth(path):
    """[(start, end, n_messages)] of every chunk of an intact file, by the mcap library."""
    from mcap.reader import make_reader
    from mcap.stream_reader import breakup_chunk

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out = []
        for ci in summary.chunk_indexes:
            f.seek(ci.chunk_start_offset + 9)
            from mcap.data_stream import ReadDataStream
            from mcap.records import Chunk

            chunk = Chunk.read(ReadDataStream(f))
            n = sum(1 for r in breakup_chunk(chunk) if type(r).__name__ == "Message")
            out.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, n))
        return out, summary.statistics.message_count


def _damaged(src, dst, start, length, mode="zero"):
    data = bytearray(src.read_bytes())
    if mode == "zero":
        data[start: start + length] = bytes(len(data[start: start + length]))
    else:
        data = data[:start]
    dst.write_bytes(bytes(data))
    return dst


def _topics(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [b.topic for t in ("/check/verdict", "/metrics") for b in read_arrays(path, t)]


def test_verify_decodes_a_zeroed_chunk_and_counts_exactly(small_run, tmp_path):
    """Defects 2 and 7: 1 KiB of zeros inside a chunk; the index is intact, the data is not."""
    mcap, _ = small_run
    chunks, total = _chunks_truth(mcap)
    start, end, n = chunks[1]
    bad = _damaged(mcap, tmp_path / "run.mcap", start + 200, 1024)
    st = scan_file(bad)
    assert st.state == "corrupt" and st.readable == total - n and st.lost == n
    with pytest.warns(UserWarning, match=rf"corrupt recording: read .* {n} messages lost"):
        df = read_metrics(bad)  # a RecordingError or a warning, never a raw ZstdError
    assert "check" in df["stage"].to_list()


@pytest.mark.parametrize("state,damage,code", [
    ("complete", None, EXIT_OK),
    ("corrupt", ("zero", 0.5, 1024), EXIT_CORRUPT),
    ("truncated", ("cut", 0.6, 0), EXIT_TRUNCATED),
    ("corrupt", ("zero", 0.0, 8), EXIT_CORRUPT),  # the magic
    ("corrupt", ("zero", -0.01, 8), EXIT_CORRUPT),  # inside the summary
])
def test_verify_exit_code_follows_the_state(small_run, tmp_path, capsys, state, damage, code):
    """Defect 3: verify's exit code is 0 only when every file is complete."""
    mcap, _ = small_run
    path = tmp_path / "run.mcap"
    if damage is None:
        shutil.copy(mcap, path)
    else:
        size = mcap.stat().st_size
        at = int(size * damage[1]) if damage[1] >= 0 else size + int(size * damage[1])
        _damaged(mcap, path, at, damage[2], damage[0])
    assert main(["recordings", "verify", str(path)]) == code
    assert state in capsys.readouterr().out


def test_unfinished_part_file_is_not_complete(small_run, tmp_path):
    mcap, _ = small_run
    shutil.copy(mcap, tmp_path / ".run.mcap.part")
    assert main(["recordings", "verify", str(tmp_path)]) == EXIT_TRUNCATED


@pytest.mark.parametrize("cut", [0, 100, 0.1, 0.5, 0.9, -40])
def test_rrd_cut_anywhere_is_never_complete(small_run, tmp_path, cut):
    """Defect 4 (a 100-byte run.rrd was `ok`), and .rrd salvage of a file cut at several points."""
    _, rrd = small_run
    data = rrd.read_bytes()
    n = cut if isinstance(cut, int) and cut >= 0 else (len(data) + cut if isinstance(cut, int) else int(len(data) * cut))
    path = tmp_path / "run.rrd"
    path.write_bytes(data[:n])
    full = scan_file(rrd)
    st = scan_file(path)
    assert full.state == "complete" and st.state in ("truncated", "corrupt") and st.readable <= full.readable
    assert main(["recordings", "verify", str(path)]) in (EXIT_TRUNCATED, EXIT_CORRUPT)
    (res,) = salvage(path)
    if st.readable == 0:
        assert res.out == "" and main(["recordings", "salvage", str(path)]) == EXIT_CORRUPT
    else:
        again = scan_file(res.out)
        assert again.state == "complete" and again.readable == st.readable == res.kept


@pytest.mark.parametrize("cut", [1, 8, 16, 31, 32, 33, 48])
def test_rrd_cut_at_its_end_is_truncated_with_every_chunk_readable(small_run, tmp_path, cut):
    """Issue 24: a .rrd cut a few bytes short (into its 32-byte footer, or into the end frame's manifest)
    is truncated, not corrupt, and keeps every chunk."""
    _, rrd = small_run
    data = rrd.read_bytes()
    path = tmp_path / "run.rrd"
    path.write_bytes(data[:-cut])
    full, st = scan_file(rrd), scan_file(path)
    assert st.state == "truncated", st.problems
    assert st.readable == full.readable and main(["recordings", "verify", str(path)]) == EXIT_TRUNCATED


def test_rrd_zeroed_chunk_is_corrupt_and_salvage_keeps_the_rest(small_run, tmp_path):
    _, rrd = small_run
    import struct

    data = bytearray(rrd.read_bytes())
    pos, chunks = 12, 0  # file header; then frames (kind u64, length u64, payload): zero the 3rd chunk's header
    while True:
        kind, length = struct.unpack_from("<QQ", data, pos)
        chunks += kind == 2
        if chunks == 3:
            break
        pos += 16 + length
    data[pos: pos + 16] = bytes(16)  # (.rrd chunks carry no checksum: damage inside a payload may decode)
    path = tmp_path / "run.rrd"
    path.write_bytes(bytes(data))
    st = scan_file(path)
    assert st.state == "corrupt" and 0 < st.readable < scan_file(rrd).readable
    (res,) = salvage(path)
    assert scan_file(res.out).state == "complete" and res.kept == st.readable


def test_salvage_keeps_every_intact_chunk_after_the_damage(small_run, tmp_path):
    """Defect 5: a bad first chunk no longer drops /check/verdict and the last /metrics rows."""
    mcap, _ = small_run
    chunks, total = _chunks_truth(mcap)
    start, end, n = chunks[0]
    bad = _damaged(mcap, tmp_path / "run.mcap", start + 100, 512)
    (res,) = salvage(bad)
    assert res.out == str(tmp_path / "run.salvaged.mcap") and res.kept == total - n
    copy = scan_file(res.out)
    assert copy.state == "complete" and copy.readable == total - n
    assert "/check/verdict" in _topics(res.out)
    (verdict,) = read_arrays(tmp_path, "/check/verdict")  # the folder: the salvaged copy, once
    assert verdict.path == res.out and np.all(verdict.arrays["feasible"])


def test_salvage_of_nothing_exits_non_zero_and_writes_nothing(tmp_path, capsys):
    """Defect 6."""
    path = tmp_path / "run.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 50)
    assert main(["recordings", "salvage", str(path)]) == EXIT_CORRUPT
    assert "nothing recoverable" in capsys.readouterr().out
    assert not (tmp_path / "run.salvaged.mcap").exists()


def test_lost_count_is_exact_or_unknown_never_a_guess(small_run, tmp_path):
    """Defect 7: cut at 10 % the loss is unknowable (reported as such); a bad chunk in a file
    without its summary is counted exactly from the writer's sequence numbers."""
    mcap, _ = small_run
    chunks, total = _chunks_truth(mcap)
    cut = _damaged(mcap, tmp_path / "cut.mcap", int(mcap.stat().st_size * 0.1), 0, "cut")
    st = scan_file(cut)
    assert st.state == "truncated" and st.lost is None and "lost: unknown" in st.describe()
    start, end, n = chunks[1]
    both = bytearray(mcap.read_bytes())
    both[start + 300: start + 400] = bytes(100)
    no_summary = tmp_path / "nosummary.mcap"
    no_summary.write_bytes(bytes(both[: chunks[-1][1] + 1]))  # summary, data end and indexes gone
    st = scan_file(no_summary)
    assert st.readable == total - n and st.lost is None  # the torn tail could hold more
    from fmlog.record.mcap_check import walk
    from fmlog.record.mcap_parse import McapScan

    scan = McapScan(str(no_summary))
    list(walk(no_summary, scan=scan))
    assert scan.lost_at_least == n


def test_a_stale_salvaged_copy_never_mixes_into_reads(small_run, tmp_path):
    """Defect 8: an old run's salvaged copy beside a newer run.mcap is ignored; a current one stands in."""
    import os

    mcap, _ = small_run
    old = tmp_path / "run.salvaged.mcap"
    shutil.copy(mcap, tmp_path / "run.mcap")
    (res,) = salvage(_damaged(mcap, tmp_path / "run.mcap", mcap.stat().st_size // 2, 0, "cut"))
    assert res.out == str(old)
    n_salvaged = len(read_metrics(tmp_path))
    assert n_salvaged == len(read_metrics(old))  # the folder reads the copy, not copy + source
    shutil.copy(mcap, tmp_path / "run.mcap")  # a new run into the folder
    t = old.stat().st_mtime_ns
    os.utime(tmp_path / "run.mcap", ns=(t + 10**9, t + 10**9))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(read_metrics(tmp_path)) == len(read_metrics(mcap))
    states = {s.path: s for s in verify(tmp_path)}
    assert "stale" in states[str(old)].role


def _fuzz_cases(data: bytes, n: int, seed: int = 18):
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        b = bytearray(data)
        kind = len(cases) % 4
        at = int(rng.integers(len(b)))
        if kind == 0:
            b[at] ^= 1 << int(rng.integers(8))
        elif kind == 1:
            width = int(rng.integers(1, 2048))
            b[at: at + width] = bytes(len(b[at: at + width]))
        elif kind == 2:
            b = b[:at]
        else:
            b[at:at] = rng.bytes(int(rng.integers(1, 64)))
        if bytes(b) != data:
            cases.append((kind, at, bytes(b)))
    return cases


def test_fuzz_verify_never_calls_damage_complete_and_readers_raise_only_recording_errors(small_run, tmp_path):
    """60 random byte-level damages (bit flips, zeroed runs, cuts, insertions) of a small MCAP."""
    mcap, _ = small_run
    path = tmp_path / "run.mcap"
    cases = _fuzz_cases(mcap.read_bytes(), 60)
    assert len(cases) == 60
    for kind, at, data in cases:
        path.write_bytes(data)
        st = scan_file(path)
        assert st.state != "complete", (kind, at)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for reader in (lambda: read_metrics(path), lambda: read_arrays(path, "/camera/1/depth")):
                try:
                    reader()
                except RecordingError:
                    pass


def test_rrd_bit_flips_are_caught_by_the_digest_its_mcap_recorded(small_run, tmp_path):
    """Issue 24: Rerun's format has no checksum and its reader accepts many flipped payload bytes; the
    recorder writes the finished .rrd's sha256 into the MCAP beside it, so verify calls every flipped
    copy corrupt, and the intact one complete."""
    import random

    from fmlog.record import topics as tp
    from fmlog.record.mcap_index import metadata

    mcap, rrd = small_run
    rec = metadata(mcap)[tp.RRD_DIGEST_METADATA]
    assert rec["file"] == rrd.name and int(rec["bytes"]) == rrd.stat().st_size
    assert scan_file(rrd).state == "complete"
    data = rrd.read_bytes()
    rng = random.Random(0)
    states = []
    for k in range(12):
        folder = tmp_path / f"flip{k}"
        folder.mkdir()
        shutil.copy(mcap, folder / mcap.name)
        flipped = bytearray(data)
        at = rng.randrange(12, len(data))
        flipped[at] ^= 1 << rng.randrange(8)
        (folder / rrd.name).write_bytes(bytes(flipped))
        st = scan_file(folder / rrd.name)
        states.append(st.state)
        assert st.state == "corrupt", (at, st.problems)
    assert main(["recordings", "verify", str(tmp_path / "flip0")]) == EXIT_CORRUPT
    alone = tmp_path / "alone"  # without its MCAP there is nothing to compare with: Rerun's reader decides
    alone.mkdir()
    shutil.copy(rrd, alone / rrd.name)
    assert scan_file(alone / rrd.name).state == "complete"


def test_a_cut_rrd_beside_its_mcap_is_still_truncated_and_names_the_recorded_size(small_run, tmp_path):
    mcap, rrd = small_run
    shutil.copy(mcap, tmp_path / mcap.name)
    (tmp_path / rrd.name).write_bytes(rrd.read_bytes()[:-16])  # into the footer: every chunk whole
    st = scan_file(tmp_path / rrd.name)
    assert st.state == "truncated" and any("16 are missing" in p for p in st.problems), st.problems
