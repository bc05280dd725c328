"""Checking and repairing Rerun `.rrd` files through Rerun's own reader.

An .rrd is a 12-byte file header (`RRF2`, version, options) followed by frames `(kind u64, length
u64, payload)`: store infos (kind 1), Arrow chunks (kind 2), blueprint activations (kind 3), then an
end frame (kind 0) whose payload is the manifest, and a 32-byte footer ending in `RRF2FOOT`.
`scan` walks the frames (to know where a file was cut and how many chunks it held) and decodes
every chunk of every store with `rerun.chunk.RrdReader`: one by one when the whole file does not
decode, so every readable chunk is counted. `salvage` keeps every chunk that decodes and has
`rerun rrd merge` write them as a complete file (with footer and manifest).
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from fmlog.errors import RecordingError

FILE_HEADER_LEN = 12
FRAME_HEADER_LEN = 16
KIND_END, KIND_STORE_INFO, KIND_CHUNK, KIND_ACTIVATION = 0, 1, 2, 3
FOOTER_LEN = 32
FOOTER_MAGIC = b"RRF2FOOT"


@dataclass
class RrdScan:
    path: str
    state: str = "complete"
    chunks: int = 0  # readable Arrow chunks, every store (recording + blueprints)
    lost: int | None = 0  # exact lost chunks; None when the file is cut (its length is unknown)
    lost_bytes: int = 0
    problems: list[str] = field(default_factory=list)
    frames: list = field(default_factory=list)  # (offset, kind, length) of each complete frame
    ended: bool = False


def rerun_cli() -> str | None:
    """The venv's `rerun` executable, if installed."""
    cand = Path(sys.executable).parent / "rerun"
    return str(cand) if cand.exists() else shutil.which("rerun")


def _frame_at(data: bytes, pos: int) -> tuple[int, int] | None:
    """(kind, length) of a credible frame header at `pos`: an end frame must be followed by exactly the footer."""
    if pos + FRAME_HEADER_LEN > len(data):
        return None
    kind, length = struct.unpack_from("<QQ", data, pos)
    end = pos + FRAME_HEADER_LEN + length
    if kind > KIND_ACTIVATION or end > len(data) or (kind == KIND_END and end + FOOTER_LEN != len(data)):
        return None
    return kind, length


def _resync(data: bytes, pos: int) -> int | None:
    """The next byte after `pos` where a chain of two credible frames (or one reaching the end) starts."""
    cands = []
    for kind in (KIND_STORE_INFO, KIND_CHUNK, KIND_ACTIVATION):
        pattern, q = struct.pack("<Q", kind), pos
        while (q := data.find(pattern, q + 1)) >= 0:
            f = _frame_at(data, q)
            if f is not None and f[1] > 0:
                nxt = q + FRAME_HEADER_LEN + f[1]
                if nxt == len(data) or _frame_at(data, nxt) is not None:
                    cands.append(q)
                    break
    return min(cands) if cands else None


def walk_frames(data: bytes, scan: RrdScan) -> int:
    """The frame walk of `scan` (no chunk decoded): fills scan.frames / problems; returns where it stopped."""
    return _frames(data, scan)


def _frames(data: bytes, scan: RrdScan) -> int:
    """Walk the frames, skipping a damaged one; returns the byte where the readable framing stops."""
    pos = FILE_HEADER_LEN
    while pos + FRAME_HEADER_LEN <= len(data):
        f = _frame_at(data, pos)
        if f is None:
            kind, length = struct.unpack_from("<QQ", data, pos)
            end = pos + FRAME_HEADER_LEN + length
            if kind == KIND_END and end <= len(data) < end + FOOTER_LEN:  # whole end frame, footer cut short
                scan.problems.append(f"the file is cut at byte {len(data)} inside its footer (the end frame at byte "
                                     f"{pos} is whole)")
                scan.lost_bytes = len(data) - pos
                return pos
            nxt = _resync(data, pos)
            if nxt is None:
                if kind <= KIND_ACTIVATION and pos + FRAME_HEADER_LEN + length > len(data):
                    scan.problems.append(f"the file is cut at byte {len(data)} inside a frame starting at byte {pos}")
                else:
                    scan.problems.append(f"frame header at byte {pos} is damaged; nothing readable after it")
                scan.lost_bytes = len(data) - pos
                return pos
            scan.problems.append(f"frame header at byte {pos} is damaged; resumed at byte {nxt}")
            pos = nxt
            continue
        scan.frames.append((pos, *f))
        pos += FRAME_HEADER_LEN + f[1]
        if f[0] == KIND_END:
            scan.ended = True
            return pos
    if pos < len(data):
        scan.problems.append(f"the file is cut at byte {len(data)} inside a frame header at byte {pos}")
        scan.lost_bytes = len(data) - pos
    return pos


def rrd_digest(path) -> dict[str, str]:
    """{"file", "bytes", "sha256"} of a finished .rrd: what the recorder writes into the MCAP beside it
    (`topics.RRD_DIGEST_METADATA`), so a bit flip that Rerun's reader accepts is still caught by verify."""
    import hashlib

    path = Path(path)
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"file": path.name, "bytes": str(path.stat().st_size), "sha256": h.hexdigest()}


def digest_check(path) -> tuple[str, str] | None:
    """The .rrd at `path` against the digest its sibling MCAP recorded at close: None when it matches or
    there is nothing to compare with (no sibling, no digest, another file's); ("corrupt", why) for other
    bytes at the recorded size or beyond; ("shorter", why) for a file cut short, whose own scan says
    whether cleanly (truncated) or not."""
    from fmlog.record import topics as tp
    from fmlog.record.mcap_index import metadata

    path = Path(path)
    for mcap in (path.with_suffix(".mcap"), path.with_name(path.stem + ".salvaged.mcap")):
        if not mcap.is_file():
            continue
        try:
            rec = metadata(mcap).get(tp.RRD_DIGEST_METADATA)
        except (OSError, ValueError):
            continue
        if not rec or rec.get("file") != path.name:
            continue
        now = rrd_digest(path)
        if now["sha256"] == rec.get("sha256"):
            return None
        size, recorded = int(now["bytes"]), int(rec.get("bytes", -1))
        if size < recorded:
            return "shorter", f"{mcap.name} recorded it at {recorded:,} bytes when it was closed; {recorded - size:,} are missing"
        return "corrupt", (f"its bytes differ from the sha256 {mcap.name} recorded when it was closed "
                           f"({recorded:,} bytes then, {size:,} now): damaged after it was written")
    return None


def count_chunks(path) -> int:
    """Every chunk of every store of an .rrd, decoded by Rerun; raises whatever Rerun raises."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "legacy format" for files without a footer
        reader = RrdReader(path)
        return sum(sum(1 for _ in reader.stream(store=s)) for s in reader.recordings() + reader.blueprints())


def _decodable_frames(data: bytes, frames: list, tmp: Path) -> list:
    """The chunk frames that Rerun decodes one at a time (each with every store-info frame)."""
    infos = b"".join(data[o: o + FRAME_HEADER_LEN + n] for o, k, n in frames if k == KIND_STORE_INFO)
    good = []
    for o, k, n in frames:
        if k != KIND_CHUNK:
            continue
        one = tmp / "one.rrd"
        one.write_bytes(data[:FILE_HEADER_LEN] + infos + data[o: o + FRAME_HEADER_LEN + n])
        try:
            if count_chunks(one) == 1:
                good.append((o, k, n))
        except Exception:  # noqa: BLE001 - a chunk Rerun cannot decode is a lost chunk
            pass
    return good


def scan(path) -> tuple[RrdScan, list]:
    """(state of one .rrd, the frames worth keeping); every chunk decoded by Rerun's reader."""
    path = Path(path)
    st = RrdScan(str(path))
    data = path.read_bytes()
    if len(data) < FILE_HEADER_LEN or data[:4] != b"RRF2":
        st.state, st.lost = "corrupt", None
        st.problems.append("not an .rrd file (no RRF2 header)")
        return st, []
    stop = _frames(data, st)
    chunks = [f for f in st.frames if f[1] == KIND_CHUNK]
    keep = [f for f in st.frames if f[1] != KIND_END]
    footer_ok = st.ended and len(data) - stop == FOOTER_LEN and data[-12:-4] == FOOTER_MAGIC
    if st.ended and not footer_ok:
        st.problems.append("the footer after the end frame is damaged")
    with tempfile.TemporaryDirectory(prefix="fmlog-rrd-") as tmp:
        source = path if footer_ok else Path(tmp) / "prefix.rrd"
        if not footer_ok:
            source.write_bytes(data[:FILE_HEADER_LEN] + b"".join(data[o: o + 16 + n] for o, _, n in keep))
        try:
            st.chunks = count_chunks(source)
            whole = st.chunks == len(chunks)
        except Exception as err:  # noqa: BLE001 - Rerun's error: find the chunks that still decode
            st.problems.append(f"Rerun's reader fails: {str(err).splitlines()[0][:160]}")
            whole = False
        if not whole:
            good = _decodable_frames(data, keep, Path(tmp))
            st.chunks = len(good)
            keep = [f for f in keep if f[1] != KIND_CHUNK or f in good]
    damaged = (not whole) or (st.ended and not footer_ok) or any("damaged" in p for p in st.problems)
    cut = not st.ended and not damaged
    st.lost = None if not st.ended or any("damaged" in p for p in st.problems) else len(chunks) - st.chunks
    if path.name.endswith(".part"):
        st.state = "unfinished"
    elif damaged:
        st.state = "corrupt"
    elif cut:
        st.state = "truncated"
        if not st.problems:
            st.problems.append(f"the file ends at byte {len(data)} without its end frame and footer")
    return st, keep


def salvage(path, out: Path) -> RrdScan:
    """Write every chunk of `path` that Rerun decodes to `out` as a complete .rrd (`rerun rrd merge`)."""
    st, keep = scan(path)
    if st.chunks == 0:
        return st
    cli = rerun_cli()
    if cli is None:
        raise RecordingError("no `rerun` executable in this environment to write the salvaged .rrd; install rerun-sdk")
    data = Path(path).read_bytes()
    with tempfile.TemporaryDirectory(prefix="fmlog-rrd-") as tmp:
        clean = Path(tmp) / "clean.rrd"
        clean.write_bytes(data[:FILE_HEADER_LEN] + b"".join(data[o: o + 16 + n] for o, _, n in keep))
        done = subprocess.run([cli, "rrd", "merge", "--continue-on-error", "-o", str(out), str(clean)],
                              capture_output=True, text=True, timeout=600)
    if done.returncode != 0 or not out.exists():
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1][:200]
        raise RecordingError(f"{path}: `rerun rrd merge` could not write {out}: {tail}")
    return st
