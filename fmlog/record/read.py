"""Readers: MCAP recordings -> numpy bundles and Polars tables (the start of `analyze`).

`read_arrays` / `read_table` / `read_metrics` take one file, a folder or many paths (a folder gives
one file per recording, see `fmlog.record.files`). An intact file is read through its summary and
chunk index, touching only the chunks of the asked topic; a damaged, truncated or unfinished
(`.part`) file is walked record by record (`fmlog.record.mcap_check`): every intact chunk is read,
a `warnings.warn` names the file and how much was lost, and the other files still load.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record import schema as own
from fmlog.record import topics as tp
from fmlog.record.decoding import FileDecoders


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


def mcap_paths(paths) -> list[Path]:
    """Expand files/folders (recursively) into the .mcap files readers read, in sorted order: one file
    per recording by the rule of `fmlog.record.files` (a salvaged copy stands in for its source)."""
    from fmlog.record.files import recording_files

    return recording_files(paths, suffixes=(".mcap",))


def iter_raw(path: Path, topics: Iterable[str] | None = None,
             time_ranges: list[tuple[int, int]] | None = None) -> Iterator[tuple[object, object, object]]:
    """Yield (schema, channel, message) records of every intact message of one file (mcap's triple),
    only those logged inside `time_ranges` [(first, last) ns] when given (by the file's chunk index).

    Damage (a torn tail, a bad chunk, a broken index) never stops the read: every intact chunk is
    read and one `warnings.warn` names the file and what was lost. A file that is not an MCAP
    recording at all raises `RecordingError`."""
    from fmlog.record.mcap_parse import McapScan
    from fmlog.record.mcap_index import walk_topics

    path = Path(path)
    scan = McapScan(str(path))
    try:
        yield from walk_topics(path, topics, scan=scan, time_ranges=time_ranges)
    except OSError as err:
        raise RecordingError(f"{path}: cannot read the recording ({err.strerror or err})") from err
    if not scan.problems:
        return
    if scan.messages == 0 and scan.state == "corrupt" and not path.name.endswith(".part"):
        raise RecordingError(f"{path}: not a readable MCAP recording ({scan.problems[0]})")
    lost = "an unknown number of messages lost" if scan.lost is None else f"{scan.lost} messages lost"
    warnings.warn(f"{path}: {scan.state} recording: read {scan.messages} intact messages, {lost} "
                  f"({scan.problems[0]}). `fmlog recordings salvage {path}` writes a repaired copy "
                  f"that readers then use in its place.", stacklevel=3)


class ProblemWindows:
    """Which problem a message of one file belongs to, by its log time: the file's windows
    ([problem_id, first, last log time] [ns], from its `fmlog.problems` metadata record)."""

    def __init__(self, windows: list):
        import bisect

        rows = sorted((int(a), int(b), str(pid)) for pid, a, b in windows)
        self._starts = [a for a, _, _ in rows]
        self._rows = rows
        self._bisect = bisect.bisect_right

    def at(self, t_ns: int) -> str:
        i = self._bisect(self._starts, t_ns) - 1
        if i >= 0 and t_ns <= self._rows[i][1]:
            return self._rows[i][2]
        return ""

    def problem_ids(self) -> list[str]:
        """Every problem with a window, in the order of their first windows."""
        return list(dict.fromkeys(pid for _, _, pid in self._rows))

    def of(self, problem_id: str) -> list[tuple[int, int]]:
        """The (first, last) log times [ns] of `problem_id`'s windows."""
        return [(a, b) for a, b, pid in self._rows if pid == problem_id]


def problem_windows(path) -> ProblemWindows | None:
    """The problem windows the file's summary lists (its `fmlog.problems` metadata record), or None
    (an older recording, one problem per channel, or a file cut before its end)."""
    from fmlog.record.mcap_index import metadata

    values = metadata(path).get(tp.PROBLEMS_METADATA)
    if not values or "windows" not in values:
        return None
    try:
        return ProblemWindows(json.loads(values["windows"]))
    except (ValueError, TypeError):
        return None


def iter_owned(path: Path, topics: Iterable[str] | None = None, decoders: FileDecoders | None = None,
               problem_id: str | None = None) -> Iterator[tuple[object, object, object, str]]:
    """`iter_raw` with each message's problem: (schema, channel, message, problem_id); with
    `problem_id`, that problem's messages only, read as a time-range query on the file's chunk index
    when the summary lists its windows (only the chunks that overlap them are decompressed).

    One channel per topic: the problem is the window holding the message's log time, from the
    summary's windows, or (a file cut before its summary) from the `/problem` messages before it in
    file order. Legacy recordings (one channel per topic and problem) name it in the channel's metadata."""
    windows = problem_windows(path)
    want = None if topics is None else set(topics)
    walked = want if (want is None or windows is not None) else want | {tp.PROBLEM}
    ranges = windows.of(problem_id) if (windows is not None and problem_id is not None) else None
    if ranges == []:
        return  # the summary lists every window of the file: this problem has none in it
    current = ""
    decoders = decoders if decoders is not None else FileDecoders()
    for schema, channel, message in iter_raw(path, walked, ranges):
        if channel.topic == tp.PROBLEM:
            try:
                current = decoders.fields(schema, channel, message.data)[1]
            except Exception as err:  # noqa: BLE001 - see _to_bundle
                raise RecordingError(f"{path}: a {tp.PROBLEM} message does not parse ({type(err).__name__})") from err
            if want is not None and tp.PROBLEM not in want:
                continue
        legacy = channel.metadata.get("problem_id")
        if legacy is not None:
            pid = legacy
        elif windows is not None:
            pid = windows.at(message.log_time)
        else:
            pid = current
        yield schema, channel, message, pid


def _to_bundle(path: Path, decoders: FileDecoders, schema, channel, message, problem_id: str = "") -> Bundle:
    try:
        return _decode(path, decoders, schema, channel, message, problem_id)
    except RecordingError:
        raise
    except Exception as err:  # noqa: BLE001 - a message that does not parse is a damaged recording
        raise RecordingError(f"{path}: a {channel.topic} message does not parse ({type(err).__name__})") from err


def _decode(path: Path, decoders: FileDecoders, schema, channel, message, problem_id: str = "") -> Bundle:
    schema_name = schema.name if schema is not None else ""
    if schema_name == own.ARRAY_BUNDLE:
        run, pid, attrs, arrays = decoders.fields(schema, channel, message.data)
    elif schema_name == own.METRICS:
        run, pid, stage, values = decoders.fields(schema, channel, message.data)
        attrs, arrays = {"stage": stage, **values}, {}
    elif schema_name.startswith("foxglove."):
        arrays, attrs = decoders.fields(schema, channel, message.data)
        run, pid = channel.metadata.get("run", ""), problem_id
    else:
        raise RecordingError(f"{path}: topic {channel.topic} has schema {schema_name!r}, which fmlog cannot decode")
    return Bundle(channel.topic, arrays, attrs, run, pid, message.log_time, str(path))


def _payload_names_problem(topic: str) -> bool:
    """Do `topic`'s messages carry their problem_id in the payload (fmlog's own schemas)?"""
    return tp.TOPICS.get(topic, ("",))[0].startswith("fmlog.")


def iter_bundles(paths, topic: str, problem_id: str | None = None) -> Iterator[Bundle]:
    """Every message of `topic` (in every file) as a Bundle, optionally only one problem's."""
    for path in mcap_paths(paths):
        decoders = FileDecoders()
        if problem_id is None and _payload_names_problem(topic):  # the window is not needed
            for schema, channel, message in iter_raw(path, [topic]):
                yield _to_bundle(path, decoders, schema, channel, message)
            continue
        for schema, channel, message, pid in iter_owned(path, [topic], decoders, problem_id):
            if problem_id is not None and pid != problem_id:
                continue
            yield _to_bundle(path, decoders, schema, channel, message, pid)


def read_arrays(paths, topic: str, problem_id: str | None = None) -> list[Bundle]:
    """All bundles of `topic` from one or many .mcap files (or folders), file by file."""
    return list(iter_bundles(paths, topic, problem_id))


def read_metadata(path) -> dict:
    """The run's `fmlog` metadata record (config, seeds, version, git revision), JSON-decoded."""
    from fmlog.record.mcap_index import metadata

    try:
        values = metadata(path).get("fmlog")
    except OSError as err:
        raise RecordingError(f"{path}: cannot read the recording ({err.strerror or err})") from err
    if values is None:
        raise RecordingError(f"{path}: no readable `fmlog` metadata record")
    return {k: _maybe_json(v) for k, v in values.items()}


def command_metadata(paths_or_dir, command: str):
    """(path, metadata) of every readable recording under `paths_or_dir` written by `fmlog <command>`;
    files whose metadata cannot be read are skipped (verify reports them)."""
    import warnings

    for path in mcap_paths(paths_or_dir):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                meta = read_metadata(path)
            except RecordingError:
                continue
        if meta.get("command") == command:
            yield path, meta


def _prefixed(stage: str, *keys: str) -> dict[str, str]:
    return {f"{stage}_{k}": k for k in keys}


# Keys of /metrics rows recorded before the one key style (no stage prefix, `init` for the initializer;
# see fmlog.plan.rows): stage -> {old key: new key}. `read_metrics` renames them on read.
LEGACY_KEYS: dict[str, dict[str, str]] = {
    "render": _prefixed("render", "time_s", "setup_s", "images", "image_mean_s", "cameras", "tries", "robot_share_min"),
    "segment": _prefixed("segment", "time_s", "valid_pixels", "points", "robot_points", "obstacle_points", "agreement",
                         "robot_iou"),
    "reconstruct": _prefixed("reconstruct", "time_s", "occupancy_s", "mesh_s", "sdf_s", "points_in_grid",
                             "occupied_voxels", "triangles"),
    "seed": {"initializer": "init", "seed_spread_rad": "spread_rad"},
}


def _maybe_json(v: str):
    try:
        return json.loads(v)
    except ValueError:
        return v


def read_metrics(paths):
    """/metrics of every file -> pl.DataFrame: run, stage, problem_id, log_time_ns + one column per key.

    Keys of older recordings are renamed to the current style on read (`LEGACY_KEYS`)."""
    import polars as pl

    rows = []
    for path in mcap_paths(paths):
        decoders = FileDecoders()
        for schema, channel, message in iter_raw(path, [tp.METRICS]):
            try:
                run, pid, stage, values = decoders.fields(schema, channel, message.data)
            except Exception as err:  # noqa: BLE001 - see _to_bundle
                raise RecordingError(f"{path}: a /metrics message does not parse ({type(err).__name__})") from err
            renames = LEGACY_KEYS.get(stage)
            if renames:
                values = {renames.get(k, k): v for k, v in values.items()}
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
