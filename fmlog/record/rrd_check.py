"""Checking and repairing Rerun `.rrd` files through Rerun itself; fmlog parses no byte of the format.

Three of Rerun's own tools decide:
- `rerun rrd verify --check-footers true` (a subprocess) decodes and interprets every message and
  checks the footer. A decoder that crashes or aborts on damaged bytes ends that process, not fmlog's.
- `rerun.chunk.RrdReader` (in this process, and only on bytes that Rerun's verify accepted, or that
  Rerun's filter wrote and its verify then accepted) counts the chunks of every store. Its warning
  "no footer/manifest" is what says that a file ends short of its footer: Rerun 0.41's verify accepts
  a file cut anywhere inside its 32-byte footer.
- `rerun rrd filter --continue-on-error` (a subprocess) copies every chunk Rerun decodes, before and
  after damage, into a complete file, without changing how the data is chunked. Salvage writes that
  copy, and the scan of a damaged file counts the chunks in it.

The verdict comes from what Rerun complains of. A complete file is one verify accepts, which the
reader then reads to its footer, and which holds at least one chunk. A file is *truncated* when every
complaint is a cut: a missing footer or manifest, or a frame that runs past the end of the file.
Any other complaint makes it *corrupt*: a message that does not decode, a damaged footer, no .rrd at
all. Lost chunks are Rerun's own count of the messages it skipped when it read on to the end, and
unknown (None) when its decoder stopped at the damage or the file was cut.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from fmlog.errors import RecordingError

# Rerun's words for a file that was cut short (every other complaint is damage).
CUT_SIGNS = ("Missing RRD footer", "no RRD manifests", "exceeds file size", "no footer/manifest")
SKIPPED_SIGN = "-- skipping"  # filter --continue-on-error: one message it could not decode, read past
RERUN_TIMEOUT_S = 600
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_LOG_PREFIX = re.compile(r"^\S+Z\s+ERROR\s+\S+:\s*")  # "2026-...Z ERROR re_log_encoding::...: "


@dataclass
class RrdScan:
    path: str
    state: str = "complete"
    chunks: int = 0  # readable Arrow chunks, every store (recording + blueprints), by Rerun's reader
    lost: int | None = 0  # chunks Rerun skipped; None when that cannot be known (cut, or the decoder stopped)
    lost_bytes: int = 0  # not known without parsing the format: always 0 here
    problems: list[str] = field(default_factory=list)  # Rerun's complaints, first words of each


def rerun_cli() -> str | None:
    """The venv's `rerun` executable, if installed."""
    cand = Path(sys.executable).parent / "rerun"
    return str(cand) if cand.exists() else shutil.which("rerun")


def _run_rerun(*args: str) -> tuple[int, str]:
    """(exit code, stdout + stderr without colour codes) of `rerun rrd ARGS`."""
    cli = rerun_cli()
    if cli is None:
        raise RecordingError("no `rerun` executable in this environment to check .rrd files; install rerun-sdk "
                             "(`make setup`)")
    try:
        done = subprocess.run([cli, "rrd", *args], capture_output=True, text=True, errors="replace",
                              timeout=RERUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return -1, f"Error: `rerun rrd {args[0]}` ran past {RERUN_TIMEOUT_S} s"
    return done.returncode, _ANSI.sub("", done.stdout + done.stderr)


def complaints(output: str) -> list[str]:
    """Rerun's complaints in a command's output: its ERROR log lines, its "Error: ..." lines and
    verify's per-file verdicts (`"x.rrd": why`); the summary "Verification failed" line left out."""
    out = []
    for line in output.splitlines():
        line = line.strip()
        if " ERROR " in line[:40]:
            out.append(_LOG_PREFIX.sub("", line))
        elif line.startswith('"') and '": ' in line:
            out.append(line.split('": ', 1)[1])
        elif line.startswith("Error:") and "Verification failed with" not in line:
            out.append(line[len("Error:"):].strip())
    return out


def verify_output(path) -> tuple[bool, list[str]]:
    """(Rerun's verify accepted the file, its complaints). "0 files verified" (Rerun found no
    recording to check, as for an empty file) is not an acceptance."""
    code, text = _run_rerun("verify", "--check-footers", "true", str(path))
    found = complaints(text)
    if code == 0 and not found and "1 file verified" not in text:
        found.append("Rerun's verify found no recording in it")
    if code != 0 and not found:
        found.append(f"`rerun rrd verify` exited with {code}: {text.strip().splitlines()[-1][:160] if text.strip() else ''}")
    return code == 0 and not found, found


def read_chunks(path) -> tuple[int, bool]:
    """(chunks of every store, whether the file ends in its footer) by `rerun.chunk.RrdReader`.
    Call it only on bytes Rerun's verify accepted (its decoder may abort the process on others)."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(path)
        n = sum(sum(1 for _ in reader.stream(store=s)) for s in reader.recordings() + reader.blueprints())
    return n, not any("no footer/manifest" in str(w.message) for w in caught)


def _kept_copy(path, out: Path) -> tuple[int, list[str]]:
    """Rerun's filter writes every chunk it decodes to `out`: (chunks in `out`, the filter's complaints)."""
    _, text = _run_rerun("filter", "--continue-on-error", "-o", str(out), str(path))
    found = complaints(text)
    if not out.exists() or out.stat().st_size == 0:
        return 0, found
    ok, why = verify_output(out)
    if not ok:  # Rerun wrote what it could decode; if its own verify rejects that, nothing is kept
        return 0, found + [f"Rerun's copy of the readable chunks did not verify: {why[0]}"]
    return read_chunks(out)[0], found


def _verdict(st: RrdScan, found: list[str], skipped: int) -> None:
    """Fill state / lost from Rerun's complaints about the file (at least one: only a file Rerun read
    whole, to its footer, has none, and that one is complete before this is asked)."""
    found = found or ["Rerun read it, but not as a whole recording"]
    cut = all(any(sign in c for sign in CUT_SIGNS) for c in found)
    st.state = "truncated" if cut else "corrupt"
    damage = [c for c in found if not any(sign in c for sign in CUT_SIGNS)]
    stopped = any(SKIPPED_SIGN not in c for c in damage)  # the decoder stopped at the damage
    st.lost = skipped if (damage and not stopped and skipped) else None
    st.problems = [f"Rerun: {c[:200]}" for c in (damage or found)]
    if cut:
        st.problems[0] = f"cut short (Rerun: {found[0][:160]})"


def scan_to(path, kept: Path | None = None) -> RrdScan:
    """The state of one .rrd by Rerun's verify, reader and filter; with `kept`, Rerun's copy of its
    readable chunks is written there when the file is not complete (what salvage keeps)."""
    path = Path(path)
    st = RrdScan(str(path))
    accepted, found = verify_output(path)
    if accepted:
        try:
            st.chunks, footer = read_chunks(path)
        except RuntimeError as err:  # e.g. the footer's CRC, which the reader checks and verify does not
            found.append(f"Rerun's reader: {str(err).splitlines()[0]}")
        else:
            if footer and st.chunks > 0:
                return _unfinished(st, path)
            found.append("no footer/manifest: Rerun's reader reads it as cut short" if not footer
                         else "it holds no chunk")
    with tempfile.TemporaryDirectory(prefix="fmlog-rrd-") as tmp:
        out = kept if kept is not None else Path(tmp) / "kept.rrd"
        st.chunks, filtered = _kept_copy(path, out)
    skipped = sum(SKIPPED_SIGN in c for c in filtered)
    _verdict(st, found + [c for c in filtered if c not in found], skipped)
    return _unfinished(st, path)


def _unfinished(st: RrdScan, path: Path) -> RrdScan:
    if path.name.endswith(".part"):
        st.state = "unfinished"
    return st


def scan(path) -> RrdScan:
    """The state of one .rrd (nothing written)."""
    return scan_to(path)


def salvage(path, out: Path) -> RrdScan:
    """Write every chunk of `path` that Rerun decodes to `out`, as a complete .rrd (`rerun rrd filter
    --continue-on-error`, which keeps the chunking); returns the source's scan (its `chunks` are the kept)."""
    out = Path(out)
    out.unlink(missing_ok=True)
    st = scan_to(path, kept=out)
    if st.chunks == 0:
        out.unlink(missing_ok=True)
    elif not out.exists():  # Rerun read it whole, to its footer (complete, or a finished .part): the copy is the file
        shutil.copyfile(path, out)
    return st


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
