"""Readers: MCAP recordings -> numpy bundles and Polars tables (the start of `analyze`).

`read_arrays` / `read_table` / `read_metrics` take one file, a folder or many paths. An intact file
is read through its summary and chunk index, touching only the chunks of the asked topic; a
truncated or unfinished (`.part`) file is salvaged in file order: every complete chunk is read, a
`warnings.warn` names the file and how much was lost, and the other files still load.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record import schema as own

MAGIC = b"\x89MCAP0\r\n"


@dataclass
class Bundle:
    """One message as arrays: `arrays` {name: ndarray (read-only)}, `attrs` (JSON), provenance."""

    topic: str
    arrays: dict[str, np.ndarray]
    attrs: dict
    run: str
    problem_id: str
    log_time_ns: int
    path: str = ""

    @property
    def log_time(self) -> int:
        return self.log_time_ns


@dataclass
class FileState:
    """What `scan` found: state in ok | truncated | corrupt | unfinished (.part, salvageable)."""

    path: str
    state: str
    messages: int = 0
    lost_estimate: int = 0
    lost_bytes: int = 0
    detail: str = ""
    channels: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "channels"}


def mcap_paths(paths) -> list[Path]:
    """Expand files/folders (recursively: *.mcap and unfinished .*.mcap.part) in sorted order."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if q.name.endswith(".mcap") or q.name.endswith(".mcap.part"))
        elif p.exists():
            out.append(p)
        else:
            raise RecordingError(f"{p}: no such recording (give .mcap files or folders holding them)")
    return out


def _intact(f, size: int) -> bool:
    if size < 2 * len(MAGIC):
        return False
    f.seek(size - len(MAGIC))
    tail = f.read(len(MAGIC))
    f.seek(0)
    return tail == MAGIC


def iter_raw(path: Path, topics: Iterable[str] | None = None, salvage_only: bool = False,
             state: FileState | None = None) -> Iterator[tuple[str, object, object]]:
    """Yield (schema_name, channel, message) records of one file; salvage if not intact."""
    from mcap.reader import SeekingReader

    topics = None if topics is None else set(topics)
    st = state or FileState(str(path), "ok")
    size = path.stat().st_size
    with open(path, "rb") as f:
        if not salvage_only and _intact(f, size):
            try:
                reader = SeekingReader(f)
                summary = reader.get_summary()
            except Exception as err:  # noqa: BLE001 - any parse failure means: fall back to salvage
                summary, st.detail = None, f"index unreadable ({err})"
            if summary is not None:
                st.channels = {c.id: c for c in summary.channels.values()}
                for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
                    st.messages += 1
                    yield schema.name if schema else "", channel, message
                return
        f.seek(0)
        yield from _salvage(f, size, topics, st)


def _salvage(f, size: int, topics, st: FileState):
    from mcap.records import Channel, Chunk, DataEnd, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    schemas, channels = {}, {}
    good_end, chunk_bytes, chunk_msgs = 0, 0, 0
    reader = StreamReader(f, emit_chunks=True)
    complete = False
    try:
        for record in reader.records:
            inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
            n_before = st.messages
            for r in inner:
                if isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Message):
                    ch = channels.get(r.channel_id)
                    st.messages += 1
                    if ch is not None and (topics is None or ch.topic in topics):
                        sc = schemas.get(ch.schema_id)
                        yield sc.name if sc else "", ch, r
            if isinstance(record, Chunk):
                chunk_bytes += f.tell() - good_end
                chunk_msgs += st.messages - n_before
            good_end = f.tell()
            if isinstance(record, DataEnd):
                complete = True
    except Exception as err:  # noqa: BLE001 - a torn record ends the readable part, whatever its error
        st.detail = f"stopped at byte {good_end} of {size}: {type(err).__name__}"
    st.channels = channels
    st.lost_bytes = size - good_end if not complete else 0
    if st.lost_bytes:
        per_msg = chunk_bytes / chunk_msgs if chunk_msgs else 0
        st.lost_estimate = max(1, round(st.lost_bytes / per_msg)) if per_msg else 1
    st.state = "unfinished" if str(st.path).endswith(".part") else ("truncated" if st.lost_bytes else "ok")
    if st.messages == 0 and not complete:
        st.state = "corrupt"
    if st.state != "ok":
        warnings.warn(f"{st.path}: {st.state} recording: read {st.messages} messages from complete chunks; "
                      f"the last chunk was lost ({st.lost_bytes} bytes, ~{st.lost_estimate} messages). "
                      f"Run `fmlog recordings salvage {st.path}` for an indexed copy.", stacklevel=3)


def _to_bundle(path: Path, schema_name: str, channel, message) -> Bundle:
    if schema_name == own.ARRAY_BUNDLE:
        run, pid, attrs, arrays = own.decode_bundle(message.data)
    elif schema_name == own.METRICS:
        run, pid, stage, values = own.decode_metrics(message.data)
        attrs, arrays = {"stage": stage, **values}, {}
    elif schema_name.startswith("foxglove."):
        from fmlog.record import foxglove as fx

        arrays, attrs = fx.decode(schema_name, message.data)
        run, pid = channel.metadata.get("run", ""), channel.metadata.get("problem_id", "")
    else:
        raise RecordingError(f"{path}: topic {channel.topic} has schema {schema_name!r}, which fmlog cannot decode")
    return Bundle(channel.topic, arrays, attrs, run, pid, message.log_time, str(path))


def iter_bundles(paths, topic: str, problem_id: str | None = None) -> Iterator[Bundle]:
    """Every message of `topic` (in every file) as a Bundle, optionally only one problem's."""
    for path in mcap_paths(paths):
        for schema_name, channel, message in iter_raw(path, [topic]):
            if problem_id is not None and channel.metadata.get("problem_id", "") != problem_id:
                continue
            yield _to_bundle(path, schema_name, channel, message)


def read_arrays(paths, topic: str, problem_id: str | None = None) -> list[Bundle]:
    """All bundles of `topic` from one or many .mcap files (or folders), file by file."""
    return list(iter_bundles(paths, topic, problem_id))


def read_metadata(path) -> dict:
    """The run's `fmlog` metadata record (config, seeds, version, git revision), JSON-decoded."""
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader

    out = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Metadata) and record.name == "fmlog":
                    out = {k: _maybe_json(v) for k, v in record.metadata.items()}
                    break
        except Exception as err:  # noqa: BLE001 - a torn file ends the search
            if not out:
                raise RecordingError(f"{path}: no readable metadata record ({type(err).__name__})") from err
    return out


def _maybe_json(v: str):
    try:
        return json.loads(v)
    except ValueError:
        return v


def read_metrics(paths):
    """/metrics of every file -> pl.DataFrame: run, stage, problem_id, log_time_ns + one column per key."""
    import polars as pl

    rows = []
    for path in mcap_paths(paths):
        for _, channel, message in iter_raw(path, ["/metrics"]):
            run, pid, stage, values = own.decode_metrics(message.data)
            rows.append({"run": run, "stage": stage, "problem_id": pid, "log_time_ns": message.log_time, **values})
    base = {"run": pl.String, "stage": pl.String, "problem_id": pl.String, "log_time_ns": pl.Int64}
    if not rows:
        return pl.DataFrame(schema=base)
    df = pl.from_dicts(rows, infer_schema_length=None, strict=False)
    return df.with_columns([pl.col(k).cast(t) for k, t in base.items()])


def read_table(paths, topic: str):
    """One row per message of `topic`: run, problem_id, log_time_ns, attrs (JSON) + one column per
    array: pl.Array when every row has the same shape and dtype, else a flat pl.List + `<name>__shape`."""
    import polars as pl

    bundles = read_arrays(paths, topic)
    cols: dict[str, object] = {
        "run": pl.Series("run", [b.run for b in bundles], pl.String),
        "problem_id": pl.Series("problem_id", [b.problem_id for b in bundles], pl.String),
        "log_time_ns": pl.Series("log_time_ns", [b.log_time_ns for b in bundles], pl.Int64),
        "attrs": pl.Series("attrs", [json.dumps(b.attrs, sort_keys=True) for b in bundles], pl.String),
    }
    names = list(dict.fromkeys(n for b in bundles for n in b.arrays))
    for name in names:
        arrs = [b.arrays.get(name) for b in bundles]
        same = all(a is not None for a in arrs) and len({(a.shape, a.dtype) for a in arrs}) == 1
        if same and arrs[0].ndim >= 1 and arrs[0].size > 0:
            cols[name] = pl.Series(name, np.stack(arrs))
        elif same and arrs[0].ndim == 0:
            cols[name] = pl.Series(name, np.stack(arrs))
        else:
            cols[name] = _list_series(name, arrs)
            cols[f"{name}__shape"] = pl.Series(f"{name}__shape", [None if a is None else list(a.shape) for a in arrs],
                                               pl.List(pl.Int64))
    return pl.DataFrame(list(cols.values()))


def _list_series(name: str, arrs: list):
    """Ragged arrays (some None) -> flat pl.List column, built through Arrow offsets (no Python lists)."""
    import polars as pl
    import pyarrow as pa

    present = [a for a in arrs if a is not None]
    dtype = np.result_type(*[a.dtype for a in present])
    sizes = np.array([0 if a is None else a.size for a in arrs], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    values = np.concatenate([a.ravel().astype(dtype, copy=False) for a in present])
    mask = pa.array([a is None for a in arrs])
    lst = pa.LargeListArray.from_arrays(pa.array(offsets), pa.array(values), mask=mask)
    return pl.Series(name, pl.from_arrow(lst))
