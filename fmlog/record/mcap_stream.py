"""The MCAP half of a recording: protobuf messages in small (64 KiB) chunks, one file per run.

Written by `Recorder`; read by `fmlog.record.read`. One channel per topic (its metadata names the
run). A problem is a time window of the file: when the problem of the messages changes, a
`/problem` message opens its window (problem_id) or closes it ("" ); on close the metadata record
`fmlog.problems` lists every window ([problem_id, first log time, last log time] [ns]), so a reader
finds a problem's messages with a time-range query on the summary's index, and a file cut before
its summary still says which message is whose through the `/problem` messages in its chunks.
The file is written as `.<name>.mcap.part` and renamed on close: a `.part` file is an unfinished
(or killed) run whose complete chunks `fmlog recordings salvage` recovers.
"""

from __future__ import annotations

import os
from pathlib import Path

from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from fmlog.record import foxglove as fx
from fmlog.record import schema as own
from fmlog.record import topics as tp

CHUNK_SIZE = 64 * 1024
PROFILE = "fmlog"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class McapStream:
    """Append-only protobuf MCAP writer: `write(topic, schema_name, message_bytes, t_ns)`."""

    def __init__(self, path: Path, run: str, compression: str = "lz4", chunk_size: int = CHUNK_SIZE):
        self.path = Path(path)
        self.part = self.path.with_name(f".{self.path.name}.part")
        self.run = run
        self._file = open(self.part, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression],
                              enable_data_crcs=True)  # verify checks every byte of the data section
        self._writer.start(profile=PROFILE, library="fmlog.record")
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._seq = 0
        self.num_messages = 0
        self._problem = ""  # the problem whose window is open ("" = none)
        self.windows: list[list] = []  # [problem_id, first log_time, last log_time] [ns], in file order

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, values)

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int) -> None:
        """An MCAP attachment record (a file carried inside the recording, e.g. the robot's URDF)."""
        self._writer.add_attachment(create_time=t_ns, log_time=t_ns, name=name, media_type=media_type, data=data)

    def _schema_id(self, name: str) -> int:
        if name not in self._schemas:
            if name.startswith("fmlog."):
                data = own.schema_data()
            else:
                data = build_file_descriptor_set(fx.CLASSES[name]).SerializeToString()
            self._schemas[name] = self._writer.register_schema(name=name, encoding="protobuf", data=data)
        return self._schemas[name]

    def _channel_id(self, topic: str, schema_name: str) -> int:
        key = (topic, schema_name)
        if key not in self._channels:
            self._channels[key] = self._writer.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=self._schema_id(schema_name),
                metadata={"run": self.run})
        return self._channels[key]

    def _add(self, topic: str, schema_name: str, data: bytes, t_ns: int) -> None:
        self._writer.add_message(self._channel_id(topic, schema_name), log_time=t_ns, data=data, publish_time=t_ns,
                                 sequence=self._seq)
        self._seq += 1
        self.num_messages += 1

    def _enter(self, problem_id: str, t_ns: int) -> None:
        """The messages from t_ns on belong to `problem_id` ("" = to no problem): one `/problem` message."""
        self._problem = problem_id
        if problem_id:
            self.windows.append([problem_id, t_ns, t_ns])
        self._add(tp.PROBLEM, own.METRICS, own.encode_metrics(self.run, problem_id, "problem", {}), t_ns)

    def write(self, topic: str, schema_name: str, data: bytes, t_ns: int, problem_id: str = "") -> None:
        if problem_id != self._problem:
            self._enter(problem_id, t_ns)
        elif problem_id:
            self.windows[-1][2] = t_ns
        self._add(topic, schema_name, data, t_ns)

    def encode_write(self, topic: str, schema_name: str, encode, args: tuple, t_ns: int, problem_id: str = "") -> None:
        """`write` the bytes of encode(*args) (the recorder hands encoders, not bytes, so that a writer
        process does the encoding)."""
        self.write(topic, schema_name, encode(*args), t_ns, problem_id)

    def encode_write_series(self, topic: str, schema_name: str, encode, args: tuple, t_ns, problem_id: str = "") -> None:
        """`write` each of the byte strings encode(*args) returns at its log time t_ns[k]: a message series
        (a plan's robot frames) encoded in one call, and handed to a writer process as one."""
        data = encode(*args)
        if len(data) != len(t_ns):
            raise ValueError(f"{topic}: the encoder returned {len(data)} messages for {len(t_ns)} log times")
        for d, t in zip(data, t_ns):
            self.write(topic, schema_name, d, int(t), problem_id)

    def close(self, final: bool = True) -> None:
        """Finish (summary + index), fsync, rename `.part` to the final name (final=False: keep the
        `.part` name, for a run that ended without closing its recorder)."""
        if self.windows:
            import json

            self._writer.add_metadata(tp.PROBLEMS_METADATA, {"windows": json.dumps(self.windows, separators=(",", ":"))})
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        if final:
            os.replace(self.part, self.path)
