"""The typed recording seams: every implementation spells out each method of its protocol, with the
protocol's parameters (names, kinds, order), and none forwards by `__getattr__`."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from pathlib import Path

import numpy as np
import pytest

from fmlog.record.protocol import McapSink, RecorderProtocol, RerunSink

ROOT = Path(__file__).resolve().parents[2]


def _capture_recorder():
    spec = importlib.util.spec_from_file_location("bench_perception_gap", ROOT / "benchmarks" / "bench_perception_gap.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.CaptureRecorder


def _resolve(name: str):
    if name == "benchmarks/bench_perception_gap.py:CaptureRecorder":
        return _capture_recorder()
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


IMPLEMENTATIONS = [
    (RecorderProtocol, "fmlog.record.recorder:Recorder"),
    (RecorderProtocol, "fmlog.record.recorder:NullRecorder"),
    (RecorderProtocol, "benchmarks/bench_perception_gap.py:CaptureRecorder"),
    (RerunSink, "fmlog.record.rerun_stream:RerunStream"),
    (RerunSink, "fmlog.record.rrd_filter:HeldRerun"),
    (RerunSink, "fmlog.record.writer_process:RerunStreamProxy"),
    (McapSink, "fmlog.record.mcap_stream:McapStream"),
    (McapSink, "fmlog.record.writer_process:McapStreamProxy"),
]


def _methods(protocol) -> list[str]:
    return [n for n, v in vars(protocol).items()
            if callable(v) and (not n.startswith("_") or n in ("__enter__", "__exit__"))]


def _params(fn) -> list[inspect.Parameter]:
    return [p for p in inspect.signature(fn).parameters.values() if p.name != "self"]


@pytest.mark.parametrize("protocol, name", IMPLEMENTATIONS, ids=[n.rsplit(":", 1)[1] for _, n in IMPLEMENTATIONS])
def test_implementation_spells_out_its_protocol(protocol, name):
    cls = _resolve(name)
    assert not any("__getattr__" in vars(c) for c in cls.__mro__ if c is not object), f"{name} forwards by __getattr__"
    for method in _methods(protocol):
        impl = inspect.getattr_static(cls, method, None)
        assert impl is not None and callable(getattr(cls, method)), f"{name} lacks {method}"
        want, have = _params(getattr(protocol, method)), _params(getattr(cls, method))
        assert [(p.name, p.kind) for p in have[:len(want)]] == [(p.name, p.kind) for p in want], \
            f"{name}.{method}{inspect.signature(getattr(cls, method))} != protocol {inspect.signature(getattr(protocol, method))}"
        extra = [p.name for p in have[len(want):]
                 if p.default is inspect.Parameter.empty and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
        assert not extra, f"{name}.{method} needs parameters the protocol does not pass: {extra}"


def test_a_recorder_and_its_streams_are_their_protocols_at_run_time(tmp_path):
    """A real Recorder with rrd='failures' (inline writer): the recorder, its MCAP stream, its held
    Rerun filter and the stream under it; NullRecorder and the benchmarks' CaptureRecorder."""
    from fmlog.record import NullRecorder, Recorder
    from fmlog.record.mcap_stream import McapStream
    from fmlog.record.rerun_stream import RerunStream
    from fmlog.record.rrd_filter import HeldRerun

    with Recorder(tmp_path, name="seam", rrd="failures") as rec:
        assert isinstance(rec, RecorderProtocol)
        assert isinstance(rec._mcap, McapStream) and isinstance(rec._mcap, McapSink)
        assert isinstance(rec._rerun, HeldRerun) and isinstance(rec._rerun, RerunSink)
        assert isinstance(rec._rerun.stream, RerunStream) and isinstance(rec._rerun.stream, RerunSink)
        with rec.set_problem("p0"):
            rec.points("/perception/points", np.zeros((3, 3), np.float32), np.zeros(3, np.int64))
            rec.end_problem(failed=False)
        assert (rec._rerun.kept, rec._rerun.dropped) == (0, 1)
    assert isinstance(NullRecorder(), RecorderProtocol)
    capture = _capture_recorder()()
    assert isinstance(capture, RecorderProtocol) and isinstance(capture, NullRecorder)
    with capture.stage("render"):
        capture.camera(0, np.ones((2, 3), np.float32), np.zeros((2, 3), np.int32), np.eye(3), np.eye(4))
        capture.points("/perception/points", np.zeros((1, 3)), np.zeros(1))  # ignored, as before
        capture.metrics("render", {"time_s": 1.0})
    assert set(capture.views) == {0} and capture.summaries == {"render": {"time_s": 1.0}}
