"""fmlog.record: every stage result -> MCAP (analysis) + Rerun (viewing); readers back to numpy/Polars.

The recording spine of the data flow: the pipeline hands results to a `Recorder` (any
`RecorderProtocol`: `NullRecorder` records nothing), which writes
`<name>.mcap` and `<name>.rrd` under one naming scheme (`TOPICS`). `fmlog.record.read` loads MCAP
files (many at once, salvaging truncated ones) into numpy bundles and Polars tables;
`fmlog recordings verify|salvage` checks and repairs files. This is the only package importing
`mcap` or `rerun`, and it imports them lazily, so `import fmlog.record` stays light.
"""

from fmlog.record.protocol import RecorderProtocol  # noqa: F401
from fmlog.record.recorder import NullRecorder, Recorder  # noqa: F401
from fmlog.record.topics import POINT_CLASSES, SEGMENTATION_CLASSES, TOPICS  # noqa: F401

__all__ = ["Recorder", "NullRecorder", "RecorderProtocol", "TOPICS", "SEGMENTATION_CLASSES", "POINT_CLASSES",
           "read_arrays", "read_metrics", "read_table", "Bundle"]


def __getattr__(name):
    if name in ("read_arrays", "read_metrics", "read_table", "Bundle"):
        from fmlog.record import read

        return getattr(read, name)
    raise AttributeError(f"module 'fmlog.record' has no attribute {name!r}")
