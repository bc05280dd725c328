"""fmlog's own protobuf schemas (ArrayBundle, Metrics), built in code: no protoc step.

`ArrayBundle` carries named numpy arrays (name, dtype, shape, raw C-order bytes) plus a JSON attrs
string; `Metrics` carries one stage summary: all of it as JSON (`values_json`, what readers use) and
its numbers again as typed `values` entries {key, value (double)}, so Foxglove can plot a metric
(message path `/metrics{stage=="optimize"}.values[:]{key=="time_s"}.value`). Both carry the run id and the problem id, so a file
holding many problems can be filtered without the channel. Used by the MCAP writer and the readers.
"""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from fmlog.errors import RecordingError

PACKAGE = "fmlog"
FILE_NAME = "fmlog/record.proto"
ARRAY_BUNDLE = "fmlog.ArrayBundle"
METRICS = "fmlog.Metrics"

_T = descriptor_pb2.FieldDescriptorProto
_FIELDS = {
    "Value": [("key", 1, _T.TYPE_STRING, False), ("value", 2, _T.TYPE_DOUBLE, False)],
    "Array": [("name", 1, _T.TYPE_STRING, False), ("dtype", 2, _T.TYPE_STRING, False),
              ("shape", 3, _T.TYPE_UINT64, True), ("data", 4, _T.TYPE_BYTES, False)],
    "ArrayBundle": [("run", 1, _T.TYPE_STRING, False), ("problem_id", 2, _T.TYPE_STRING, False),
                    ("attrs_json", 3, _T.TYPE_STRING, False), ("arrays", 4, _T.TYPE_MESSAGE, True)],
    "Metrics": [("run", 1, _T.TYPE_STRING, False), ("problem_id", 2, _T.TYPE_STRING, False),
                ("stage", 3, _T.TYPE_STRING, False), ("values_json", 4, _T.TYPE_STRING, False),
                ("values", 5, _T.TYPE_MESSAGE, True)],
}
_MESSAGE_TYPES = {("ArrayBundle", "arrays"): "Array", ("Metrics", "values"): "Value"}


@lru_cache(maxsize=1)
def file_descriptor_proto() -> descriptor_pb2.FileDescriptorProto:
    """The FileDescriptorProto of fmlog/record.proto (proto3)."""
    fdp = descriptor_pb2.FileDescriptorProto(name=FILE_NAME, package=PACKAGE, syntax="proto3")
    for msg_name, fields in _FIELDS.items():
        msg = fdp.message_type.add(name=msg_name)
        for name, number, ftype, repeated in fields:
            f = msg.field.add(name=name, number=number, type=ftype)
            f.label = _T.LABEL_REPEATED if repeated else _T.LABEL_OPTIONAL
            if ftype == _T.TYPE_MESSAGE:
                f.type_name = f".{PACKAGE}.{_MESSAGE_TYPES[msg_name, name]}"
    return fdp


@lru_cache(maxsize=1)
def _classes() -> dict[str, type]:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file_descriptor_proto())
    return {f"{PACKAGE}.{n}": message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{n}"))
            for n in _FIELDS}


def message_class(full_name: str) -> type:
    """Generated class of `fmlog.ArrayBundle` or `fmlog.Metrics`."""
    return _classes()[full_name]


def schema_data() -> bytes:
    """Serialized FileDescriptorSet for an MCAP protobuf schema record."""
    return descriptor_pb2.FileDescriptorSet(file=[file_descriptor_proto()]).SerializeToString()


def encode_bundle(run: str, problem_id: str, attrs: dict | None, arrays: dict[str, np.ndarray]) -> bytes:
    """Serialize named arrays (any numeric/bool dtype, any shape) + JSON-able attrs."""
    msg = message_class(ARRAY_BUNDLE)(run=run, problem_id=problem_id or "", attrs_json=_dumps(attrs or {}))
    for name, value in arrays.items():
        arr = np.asarray(value)
        if arr.dtype.kind not in "biufc":
            raise RecordingError(f"array {name!r} has dtype {arr.dtype}; record numeric or bool arrays only")
        a = msg.arrays.add(name=name, dtype=arr.dtype.str, data=np.ascontiguousarray(arr).tobytes())
        a.shape.extend(arr.shape)
    return msg.SerializeToString()


def decode_bundle(data: bytes) -> tuple[str, str, dict, dict[str, np.ndarray]]:
    """-> (run, problem_id, attrs, arrays); arrays are read-only views on the message bytes."""
    return bundle_fields(message_class(ARRAY_BUNDLE).FromString(data))


def bundle_fields(msg) -> tuple[str, str, dict, dict[str, np.ndarray]]:
    """A parsed `fmlog.ArrayBundle` -> (run, problem_id, attrs, arrays), as `decode_bundle`."""
    arrays = {a.name: np.frombuffer(a.data, dtype=np.dtype(a.dtype)).reshape(tuple(a.shape)) for a in msg.arrays}
    return msg.run, msg.problem_id, json.loads(msg.attrs_json or "{}"), arrays


def encode_metrics(run: str, problem_id: str, stage: str, summary: dict) -> bytes:
    """One stage summary: every value as JSON, and every number (bools as 0/1) as a typed `values` entry."""
    msg = message_class(METRICS)(run=run, problem_id=problem_id or "", stage=stage, values_json=_dumps(summary))
    for k, v in summary.items():
        if isinstance(v, (bool, int, float, np.number)) and not isinstance(v, str):
            msg.values.add(key=k, value=float(v))
    return msg.SerializeToString()


def decode_metrics(data: bytes) -> tuple[str, str, str, dict]:
    """-> (run, problem_id, stage, flat scalars)."""
    return metrics_fields(message_class(METRICS).FromString(data))


def metrics_fields(msg) -> tuple[str, str, str, dict]:
    """A parsed `fmlog.Metrics` -> (run, problem_id, stage, flat scalars), as `decode_metrics`."""
    return msg.run, msg.problem_id, msg.stage, json.loads(msg.values_json or "{}")


def _dumps(obj) -> str:
    try:
        return json.dumps(obj, default=_json_default, sort_keys=True)
    except (TypeError, ValueError) as err:
        raise RecordingError(f"attrs/summary must be JSON-able (str, int, float, bool, lists, dicts): {err}") from err


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray) and o.size <= 64:
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON-able (record large arrays with rec.arrays)")
