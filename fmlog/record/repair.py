"""Checking and repairing recordings: `fmlog recordings verify | salvage` (both formats).

`verify` reads every byte it judges: for MCAP every chunk is decompressed and CRC-checked and every
message parsed (`fmlog.record.mcap_check`); an .rrd is judged by Rerun's own verify, reader and
filter (`fmlog.record.rrd_check`). Each file gets a state — complete, truncated (cut short: everything
before the cut is readable), corrupt (damaged inside, or not a recording), unfinished (a `.part`
file: a run still writing or killed) — with the exact count of readable messages (MCAP) or chunks
(.rrd) and of lost ones where that can be known. `salvage` writes every intact message (chunk),
before and after any damage, to `X.salvaged.mcap` / `X.salvaged.rrd`, which readers then use in
place of the source (the rule is in `fmlog.record.files`).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fmlog.errors import RecordingError
from fmlog.record import files

# Exit codes of `fmlog recordings verify` / `salvage` (2 is bad input, as for every command).
EXIT_OK = 0  # verify: every file complete; salvage: a copy was written (or nothing needed one)
EXIT_TRUNCATED = 3  # verify: some file truncated or unfinished, none corrupt
EXIT_CORRUPT = 4  # verify: some file corrupt; salvage: nothing could be recovered from some file
SALVAGE_LIBRARY = "fmlog.record.salvage"


@dataclass
class FileState:
    """One file as verify (or salvage) found it."""

    path: str
    format: str  # mcap | rrd
    state: str  # complete | truncated | corrupt | unfinished
    readable: int = 0
    lost: int | None = 0  # None: cannot be known (the file is cut; what followed is gone)
    lost_bytes: int = 0
    unit: str = "messages"  # messages (MCAP) | chunks (.rrd)
    problems: list[str] = field(default_factory=list)
    role: str = ""  # salvaged copy / stale salvaged copy / superseded by a salvaged copy
    salvaged_to: str = ""

    def as_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        lost = "" if self.lost == 0 else (", lost: unknown" if self.lost is None else f", {self.lost} lost")
        if self.lost is None and self.lost_bytes:
            lost += f" ({self.lost_bytes} bytes unreadable at the end)"
        text = f"{self.state} ({self.readable} {self.unit} readable{lost})"
        if self.problems and self.state != "complete":
            text += f": {self.problems[0]}"
        return text + (f" [{self.role}]" if self.role else "")


def _scan_mcap(path: Path) -> FileState:
    from fmlog.record.mcap_check import walk
    from fmlog.record.mcap_parse import McapScan

    scan = McapScan(str(path))
    for _ in walk(path, decode=True, scan=scan):
        pass
    return FileState(str(path), "mcap", scan.state, scan.messages, scan.lost, scan.lost_bytes,
                     problems=list(scan.problems))


def _scan_rrd(path: Path) -> FileState:
    from fmlog.record import rrd_check

    st = rrd_check.scan(path)
    return FileState(str(path), "rrd", st.state, st.chunks, st.lost, st.lost_bytes, "chunks", list(st.problems))


def scan_file(path) -> FileState:
    """State of one recording file (.mcap / .rrd, or their .part)."""
    path = Path(path)
    parts = files.split_name(path)
    if parts is None:
        raise RecordingError(f"{path}: not a recording (expected .mcap, .rrd or their .part files)")
    digest = None
    if parts[1] == ".rrd" and parts[2] == "final":  # cross-checked against the digest its MCAP recorded
        from fmlog.record.rrd_check import digest_check

        digest = digest_check(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = _scan_rrd(path) if parts[1] == ".rrd" else _scan_mcap(path)
    if digest is not None and digest[0] == "corrupt":  # damaged after it was written, whatever Rerun accepts
        st.state, st.lost = ("unfinished" if st.state == "unfinished" else "corrupt"), None
        st.problems.insert(0, digest[1])
    elif digest is not None:  # shorter than recorded: the cut, with the recorded size
        st.problems.append(digest[1])
    if parts[2] == "salvaged":
        st.role = ("stale salvaged copy: its source was rewritten after it; readers ignore it, delete it"
                   if files.is_stale(path) else "salvaged copy: readers use it in place of its source")
    return st


def verify(target) -> list[FileState]:
    """Every .mcap/.rrd (and .part) under `target` (a file or folder), each decoded in full."""
    paths = files.recording_files(target, every=True)
    if not paths:
        raise RecordingError(f"{target}: holds no recordings (.mcap, .rrd or their .part files)")
    chosen = set(files.recording_files(target)) if Path(target).is_dir() else set(paths)
    states = [scan_file(p) for p in paths]
    for st in states:
        p = Path(st.path)
        if p not in chosen and files.split_name(p)[2] != "salvaged":
            st.role = "not read: readers use " + ", ".join(
                q.name for q in chosen if q.parent == p.parent and files.split_name(q)[:2] == files.split_name(p)[:2])
    return states


def exit_code(states: list[FileState]) -> int:
    if any(s.state == "corrupt" for s in states):
        return EXIT_CORRUPT
    return EXIT_TRUNCATED if any(s.state != "complete" for s in states) else EXIT_OK


@dataclass
class SalvageResult:
    """What `salvage` did with one file: the source's state and the copy written (out == "" if none)."""

    source: FileState
    out: str = ""
    kept: int = 0
    note: str = ""

    def describe(self) -> str:
        s = self.source
        if not self.out:
            return f"{s.path}: {s.describe()}; {self.note}"
        lost = "an unknown number" if s.lost is None else str(s.lost)
        return (f"{s.path}: {s.state}; kept {self.kept} {s.unit}, lost {lost}; wrote {self.out} "
                f"(readers now use it in place of {Path(s.path).name})")


def salvage(target, out=None) -> list[SalvageResult]:
    """Salvage one file, or every damaged recording of a folder (salvaged copies excepted)."""
    target = Path(target)
    if target.is_dir():
        if out is not None:
            raise RecordingError(f"--out {out}: only for a single file; a folder's copies go beside their sources")
        paths = [p for p in files.recording_files(target, every=True) if files.split_name(p)[2] != "salvaged"]
        if not paths:
            raise RecordingError(f"{target}: holds no recordings (.mcap, .rrd or their .part files)")
        return [salvage_file(p) for p in paths]
    if not target.exists():
        raise RecordingError(f"{target}: no such recording")
    return [salvage_file(target, out)]


def salvage_file(path: Path, out=None) -> SalvageResult:
    """Write every intact message/chunk of `path` to `out` (default `X.salvaged.<fmt>` beside it)."""
    st = scan_file(path)
    if st.state == "complete":
        return SalvageResult(st, kept=st.readable, note="complete: nothing to salvage")
    dest = Path(out) if out is not None else files.salvaged_path(path)
    fmt = files.split_name(path)[1]
    if not dest.name.endswith(fmt) or dest.name.endswith(".part"):
        raise RecordingError(f"--out {dest}: must end in {fmt}, like its source")
    if dest.resolve() == path.resolve():
        raise RecordingError(f"--out {dest}: the salvaged copy must not overwrite its source; pass another --out")
    if dest.is_dir():
        raise RecordingError(f"--out {dest}: is a folder; give a file name")
    if st.readable == 0:
        return SalvageResult(st, note="nothing recoverable: no copy written")
    tmp = dest.with_name(f".{dest.name}.part")
    try:
        if st.format == "mcap":
            kept = _salvage_mcap(path, tmp, st)
        else:
            from fmlog.record import rrd_check

            kept = rrd_check.salvage(path, tmp).chunks
        check = scan_file(tmp)
        if check.state not in ("complete", "unfinished") or check.readable != kept:
            raise RecordingError(f"{path}: the salvaged copy did not verify ({check.describe()})")
        tmp.replace(dest)
    finally:
        tmp.unlink(missing_ok=True)
    return SalvageResult(st, str(dest), kept)


def _salvage_mcap(path: Path, out: Path, st: FileState) -> int:
    from mcap.writer import Writer

    from fmlog.record.mcap_check import walk
    from fmlog.record.mcap_parse import McapScan

    scan = McapScan(str(path))
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    kept = 0
    with open(out, "wb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        w = Writer(f, chunk_size=64 * 1024, enable_data_crcs=True)
        w.start(profile="fmlog", library=SALVAGE_LIBRARY)
        for _, ch, msg in walk(path, decode=True, scan=scan):
            if ch.id not in channel_ids:
                sc = scan.schemas.get(ch.schema_id)
                if sc is not None and sc.id not in schema_ids:
                    schema_ids[sc.id] = w.register_schema(sc.name, sc.encoding, sc.data)
                channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding,
                                                        schema_ids.get(ch.schema_id, 0), dict(ch.metadata))
            w.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
            kept += 1
        for name, values in scan.metadata.items():
            w.add_metadata(name, values)
        w.add_metadata("fmlog.salvage", {"source": Path(path).name, "source_state": st.state,
                                         "kept": str(kept), "lost": json.dumps(st.lost),
                                         "problem": st.problems[0] if st.problems else ""})
        w.finish()
    return kept
