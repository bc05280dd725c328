"""`fmlog recordings info PATH`: what a recording holds, like `mcap info`, `rerun rrd stats`, `ros2 bag info`.

Per file: problems, topics with their schema and message counts, time span, the run's config and
git revision (MCAP: from the summary section and the `fmlog` metadata record, read with mcap's own
reader; a file without a summary is read message by message). A `.rrd` reports its recording id,
entity paths and chunks (Rerun's own reader). Damage is `fmlog recordings verify`'s job; info says
only whether the summary was there.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fmlog.errors import RecordingError
from fmlog.record import topics as tp


@dataclass
class RecordingInfo:
    path: str
    format: str  # "mcap" | "rrd"
    size_bytes: int
    summary: bool  # MCAP: the summary section was read (else the messages were counted one by one)
    messages: int
    problems: list[str] = field(default_factory=list)
    topics: dict[str, dict] = field(default_factory=dict)  # topic -> {"schema", "messages"}
    start_ns: int | None = None
    end_ns: int | None = None
    run: dict = field(default_factory=dict)  # run id, fmlog_version, git_revision, command, created, rrd
    config: dict = field(default_factory=dict)
    attachments: list[str] = field(default_factory=list)
    chunks: int | None = None  # .rrd

    @property
    def duration_s(self) -> float | None:
        return None if self.start_ns is None or self.end_ns is None else (self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        return {**asdict(self), "duration_s": self.duration_s}

    def describe(self) -> str:
        """A few aligned lines for a terminal."""
        lines = [f"{self.path}  ({self.format}, {self.size_bytes / 1e6:.2f} MB"
                 + ("" if self.format == "rrd" else ", summary" if self.summary else ", no summary: counted by reading")
                 + ")"]
        r = self.run
        if self.format == "rrd":
            lines.append(f"  recording  {r.get('recording_id', '?')}")
        elif r:
            lines.append(f"  run        {r.get('run', '?')}  command {r.get('command', '?')}  fmlog {r.get('fmlog_version', '?')}"
                         f"  revision {r.get('git_revision', '?')}")
        if self.problems:
            shown = ", ".join(self.problems[:5]) + (f", ... ({len(self.problems)} in all)" if len(self.problems) > 5 else "")
            lines.append(f"  problems   {len(self.problems)}: {shown}")
        if self.start_ns is not None:
            start = _dt.datetime.fromtimestamp(self.start_ns / 1e9, _dt.timezone.utc).isoformat(timespec="seconds")
            lines.append(f"  time span  {start} + {self.duration_s:.2f} s")
        if self.config:
            flat = ", ".join(f"{k}={v}" for k, v in self.config.items() if not isinstance(v, dict))
            lines.append(f"  config     {flat}" if flat else f"  config     {', '.join(self.config)}")
        if self.attachments:
            lines.append(f"  attachments {', '.join(self.attachments)}")
        if self.chunks is not None:
            lines.append(f"  chunks     {self.chunks:,}")
        lines.append(f"  {'topics' if self.format == 'mcap' else 'entities'}     {len(self.topics)}, "
                     f"{self.messages:,} {'messages' if self.format == 'mcap' else 'chunks'}")
        width = max((len(t) for t in self.topics), default=0)
        for t, v in sorted(self.topics.items()):
            lines.append(f"    {t:<{width}}  {v['messages']:>7,}  {v.get('schema', '')}")
        return "\n".join(lines)


def _run_metadata(records) -> tuple[dict, dict]:
    """(run fields, config) from the `fmlog` metadata record (values are strings, JSON where not str)."""
    for m in records:
        if m.name != "fmlog":
            continue
        run = {}
        for k, v in m.metadata.items():
            try:
                run[k] = json.loads(v)
            except ValueError:
                run[k] = v
        config = run.pop("config", {})
        return {k: v for k, v in run.items() if k not in ("seeds",)}, config if isinstance(config, dict) else {}
    return {}, {}


def mcap_info(path: Path) -> RecordingInfo:
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    info = RecordingInfo(str(path), "mcap", path.stat().st_size, False, 0)
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
        except (McapError, ValueError, OSError) as err:
            raise RecordingError(f"{path}: not an MCAP recording ({err})") from None
        if summary is not None and summary.statistics is not None:
            info.summary = True
            st = summary.statistics
            info.messages, info.start_ns, info.end_ns = st.message_count, st.message_start_time, st.message_end_time
            counts = Counter()
            for cid, n in st.channel_message_counts.items():
                counts[cid] += n
            _channels(info, summary.channels, summary.schemas, counts)
            _windowed_problems(info, path)
            info.attachments = [a.name for a in summary.attachment_indexes]
            f.seek(0)
            try:
                info.run, info.config = _run_metadata(make_reader(f).iter_metadata())
            except McapError:
                pass
            return info
    return _count_by_reading(path, info)


def _channels(info: RecordingInfo, channels: dict, schemas: dict, counts: Counter) -> None:
    problems = set()
    for cid, ch in channels.items():
        sc = schemas.get(ch.schema_id)
        t = info.topics.setdefault(ch.topic, {"schema": sc.name if sc else "", "messages": 0})
        t["messages"] += int(counts.get(cid, 0))
        if ch.metadata.get("problem_id"):
            problems.add(ch.metadata["problem_id"])
    info.problems = sorted(problems)


def _windowed_problems(info: RecordingInfo, path: Path) -> None:
    """The problems of a one-channel-per-topic file, from its summary's windows (`fmlog.problems`)."""
    from fmlog.record.read import problem_windows

    windows = problem_windows(path)
    if windows is not None:
        info.problems = sorted(set(info.problems) | set(windows.problem_ids()))


def _count_by_reading(path: Path, info: RecordingInfo) -> RecordingInfo:
    """No summary (a killed or truncated file): read the records in order until the file ends or breaks."""
    from mcap.exceptions import McapError
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    from fmlog.record.decoding import FileDecoders

    channels, schemas, counts, meta, opened = {}, {}, Counter(), [], set()
    decoders = FileDecoders()
    with open(path, "rb") as f:
        try:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Message):
                    counts[r.channel_id] += 1
                    ch = channels.get(r.channel_id)
                    if ch is not None and ch.topic == tp.PROBLEM:  # one channel per topic: /problem opens a window
                        try:
                            opened.add(decoders.fields(schemas.get(ch.schema_id), ch, r.data)[1])
                        except Exception:  # noqa: BLE001 - a damaged message names no problem; verify says what is lost
                            pass
                    info.messages += 1
                    info.start_ns = r.log_time if info.start_ns is None else min(info.start_ns, r.log_time)
                    info.end_ns = r.log_time if info.end_ns is None else max(info.end_ns, r.log_time)
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Metadata):
                    meta.append(r)
                elif isinstance(r, Attachment):
                    info.attachments.append(r.name)
        except (McapError, ValueError, EOFError, OSError):
            pass  # the readable part is what info reports; `fmlog recordings verify` says what is lost
    _channels(info, channels, schemas, counts)
    info.problems = sorted(set(info.problems) | opened)
    info.run, info.config = _run_metadata(meta)
    return info


def rrd_info(path: Path) -> RecordingInfo:
    from rerun.chunk import RrdReader

    try:
        reader = RrdReader(path)
        stores = reader.recordings()
    except Exception as err:  # noqa: BLE001 - Rerun raises its own error types for a file it cannot read
        raise RecordingError(f"{path}: not a Rerun recording ({type(err).__name__}: {err})") from None
    info = RecordingInfo(str(path), "rrd", path.stat().st_size, True, 0, chunks=0)
    entities = Counter()
    for store in stores:
        info.run.setdefault("recording_id", store.recording_id)
        for c in reader.stream(store=store):
            entities[str(c.entity_path)] += 1
            info.chunks += 1
    info.messages = info.chunks
    info.topics = {e: {"messages": n} for e, n in entities.items()}
    return info


def recordings_info(target) -> list[RecordingInfo]:
    """Info on the recording `target` or on every recording in the folder `target` (one file per
    recording, by the rule of `fmlog.record.files`)."""
    from fmlog.record.files import recording_files

    target = Path(target)
    if not target.exists():
        raise RecordingError(f"{target}: no such file or folder")
    files = [target] if target.is_file() else recording_files(target)
    if not files:
        raise RecordingError(f"{target}: no .mcap or .rrd recordings in it")
    return [rrd_info(p) if p.name.endswith((".rrd", ".rrd.part")) else mcap_info(p) for p in files]
