"""Checking and repairing recordings: the state of each .mcap/.rrd and an indexed copy of a torn MCAP.

Behind `fmlog recordings verify|salvage`. A killed run leaves `.<name>.mcap.part` (every complete
64 KiB chunk readable) and `.<name>.rrd.part`; `salvage` rewrites what can be read as a valid,
indexed MCAP that the fast (summary-based) readers accept.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

from fmlog.errors import RecordingError
from fmlog.record.read import FileState, _intact, iter_raw, read_metadata

SUFFIXES = (".mcap", ".mcap.part", ".rrd", ".rrd.part")


def recording_files(directory) -> list[Path]:
    d = Path(directory)
    if d.is_file():
        return [d]
    if not d.is_dir():
        raise RecordingError(f"{d}: no such folder of recordings")
    return sorted(p for p in d.rglob("*") if p.is_file() and p.name.endswith(SUFFIXES))


def scan_mcap(path: Path) -> FileState:
    """State of one MCAP: intact files from their statistics, others by reading every chunk."""
    from mcap.reader import SeekingReader

    st = FileState(str(path), "ok")
    with open(path, "rb") as f:
        if _intact(f, path.stat().st_size) and not path.name.endswith(".part"):
            try:
                summary = SeekingReader(f).get_summary()
                if summary is not None and summary.statistics is not None:
                    st.messages = summary.statistics.message_count
                    return st
            except Exception as err:  # noqa: BLE001 - unreadable index: fall through to salvage
                st.detail = f"index unreadable ({type(err).__name__})"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in iter_raw(path, salvage_only=True, state=st):
            pass
    if st.state == "ok" and path.name.endswith(".part"):
        st.state = "unfinished"
    return st


def rerun_cli() -> str | None:
    """The venv's `rerun` executable, if installed."""
    cand = Path(sys.executable).parent / "rerun"
    return str(cand) if cand.exists() else shutil.which("rerun")


def scan_rrd(path: Path) -> FileState:
    """`rerun rrd verify`; a `.part` file is an unfinished run whatever it says."""
    cli = rerun_cli()
    if cli is None:
        raise RecordingError("no `rerun` executable found to verify .rrd files; install rerun-sdk in this venv")
    out = subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    tail = (out.stderr.strip().splitlines() or [""])[-1][:200]
    state = "ok" if out.returncode == 0 else "corrupt"
    if path.name.endswith(".part"):
        state = "unfinished"
    return FileState(str(path), state, detail=tail if out.returncode else "rerun rrd verify: ok")


def verify(directory) -> list[FileState]:
    return [scan_rrd(p) if ".rrd" in p.name else scan_mcap(p) for p in recording_files(directory)]


def default_salvage_path(path: Path) -> Path:
    name = path.name
    if name.endswith(".part"):
        name = name[: -len(".part")].lstrip(".")
    stem = name[: -len(".mcap")] if name.endswith(".mcap") else name
    return path.with_name(f"{stem}.salvaged.mcap")


def salvage(path, out=None) -> FileState:
    """Copy every readable message (schemas, channels, metadata) of `path` into a valid indexed MCAP."""
    from mcap.writer import Writer

    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: no such recording")
    if ".rrd" in path.name:
        raise RecordingError(f"{path}: salvage handles .mcap files; for .rrd try `rerun rrd verify {path}`")
    out = Path(out) if out is not None else default_salvage_path(path)
    if out.resolve() == path.resolve():
        raise RecordingError(f"{out}: the salvaged copy must not overwrite its source; pass another --out")
    st = FileState(str(path), "ok")
    schema_ids: dict[str, int] = {}
    channel_ids: dict[int, int] = {}
    tmp = out.with_name(f".{out.name}.part")
    with open(tmp, "wb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        w = Writer(f, chunk_size=64 * 1024)
        w.start(profile="fmlog", library="fmlog.record.salvage")
        try:
            meta = read_metadata(path)
        except RecordingError:
            meta = {}
        if meta:
            import json

            w.add_metadata("fmlog", {k: v if isinstance(v, str) else json.dumps(v) for k, v in meta.items()})
        schemas = {}
        for schema_name, ch, msg in iter_raw(path, salvage_only=True, state=st):
            if ch.id not in channel_ids:
                if schema_name not in schema_ids:
                    schemas[schema_name] = _schema_data(path, ch.schema_id)
                    schema_ids[schema_name] = w.register_schema(schema_name, "protobuf", schemas[schema_name])
                channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, schema_ids[schema_name],
                                                        dict(ch.metadata))
            w.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()
    tmp.replace(out)
    st.detail = f"wrote {out}"
    return st


def _schema_data(path: Path, schema_id: int) -> bytes:
    from mcap.records import Chunk, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                for r in breakup_chunk(record) if isinstance(record, Chunk) else [record]:
                    if isinstance(r, Schema) and r.id == schema_id:
                        return r.data
        except Exception as err:  # noqa: BLE001
            raise RecordingError(f"{path}: schema {schema_id} unreadable ({type(err).__name__})") from err
    raise RecordingError(f"{path}: schema {schema_id} not found before the file ends")
