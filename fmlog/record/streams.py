"""The recorder's streams, as factories passed as objects (`Recorder` -> `writer_process`).

Each factory builds one stream where it is called: in the recorder's process for `writer="inline"`,
in the writer process for `writer="process"` (pickled by reference, module and name). This module
imports neither mcap nor rerun: a factory imports its stream's module only when called, so a
recorder whose streams live in the writer process never pays those imports itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from fmlog.record.mcap_stream import McapStream
    from fmlog.record.rerun_stream import RerunStream
    from fmlog.record.rrd_filter import HeldRerun


def mcap_stream(path: Path, run: str, compression: str = "lz4") -> McapStream:
    """The MCAP stream of one recording (`fmlog.record.protocol.McapSink`)."""
    from fmlog.record.mcap_stream import McapStream

    return McapStream(path, run, compression=compression)


def rerun_stream(path: Path, run: str, metadata: dict, recording_id: str | None = None,
                 flush_stages: bool = False, expect_motion: bool = False) -> RerunStream:
    """The .rrd stream of one recording, every problem kept (`--rrd all`; a `RerunSink`)."""
    from fmlog.record.rerun_stream import RerunStream

    return RerunStream(path, run, metadata, recording_id, flush_stages, expect_motion)


def held_rerun_stream(path: Path, run: str, metadata: dict, recording_id: str | None = None,
                      flush_stages: bool = False, expect_motion: bool = False) -> HeldRerun:
    """The .rrd stream that keeps only the problems that failed (`--rrd failures`): a `RerunStream`
    wrapped in `HeldRerun`, which holds each problem's calls until it knows."""
    from fmlog.record.rrd_filter import HeldRerun

    return HeldRerun(rerun_stream(path, run, metadata, recording_id, flush_stages, expect_motion))


StreamFactory = Callable[..., object]  # one of the factories above
