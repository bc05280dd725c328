"""Which problems reach the `.rrd`: the `--rrd all|failures|none` choice of throughput-bound runs.

The MCAP is the system of record and always holds every problem; the `.rrd` is for looking at a
run. `Recorder(rrd=...)` takes one of `RRD_CHOICES`:

- `all` (default): every Rerun call goes straight to the shard's `RerunStream`;
- `none`: no `.rrd` is written at all;
- `failures`: `HeldRerun` holds the Rerun calls of the current problem in memory, and the
  pipeline's `Recorder.end_problem(failed=...)` replays them into the stream (a failed problem)
  or drops them (a solved one), so a dropped problem costs no Rerun encoding or writing. A problem
  the pipeline never ends (it raised, or the next one started first) is kept. A killed run loses
  the problem it was holding from its `.rrd` (its MCAP loses at most the last chunk, as always).
"""

from __future__ import annotations

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record.protocol import RerunSink

RRD_CHOICES = ("all", "failures", "none")
RRD_HELP = ("which problems the .rrd shards show: all (default), failures (only the problems that failed; "
            "the MCAP still holds every problem) or none (no .rrd written)")


def check_rrd(value: str, where: str = "Recorder.rrd") -> str:
    """`value` if it is one of `RRD_CHOICES`, else a RecordingError naming `where`."""
    if value not in RRD_CHOICES:
        raise RecordingError(f"{where} = {value!r}: allowed {', '.join(RRD_CHOICES)}")
    return value


def _snapshot(x):
    """A copy of the arrays in a held call's arguments (callers may reuse their buffers meanwhile)."""
    if isinstance(x, np.ndarray):
        return x.copy()
    if isinstance(x, dict):
        return {k: _snapshot(v) for k, v in x.items()}
    if type(x) in (list, tuple):
        return type(x)(_snapshot(v) for v in x)
    if hasattr(x, "__array__") and hasattr(x, "shape"):  # a tensor: its values now, as numpy
        return np.array(x, copy=True)
    return x


class HeldRerun:
    """A `RerunStream` whose calls from a problem's start to `end_problem` are held, then replayed
    in their order (kept) or dropped. Calls outside a problem pass straight through.

    Implements `fmlog.record.protocol.RerunSink`, every call spelled out."""

    def __init__(self, stream: RerunSink):
        self.stream = stream
        self._held: list[tuple[str, tuple]] | None = None  # None: no problem open
        self.kept = self.dropped = 0

    @property
    def path(self):
        return self.stream.path

    def _call(self, name: str, *args) -> None:
        if self._held is None:
            getattr(self.stream, name)(*args)
        else:
            self._held.append((name, _snapshot(args)))

    def new_problem(self, index: int) -> None:
        self.end_problem(keep=True)
        self._held = [("new_problem", (index,))]

    def end_problem(self, keep: bool) -> None:
        """Replay (keep) or drop the open problem's calls; later calls pass through until the next problem."""
        held, self._held = self._held, None
        if held is None:
            return
        if not keep:
            self.dropped += 1
            return
        self.kept += 1
        for name, args in held:
            getattr(self.stream, name)(*args)

    def set_time(self, timeline: str, value: int) -> None:
        self._call("set_time", timeline, value)

    def scene(self, problem) -> None:
        self._call("scene", problem)

    def ik_solutions(self, T_base_tool, q_rad, goal_index) -> None:
        self._call("ik_solutions", T_base_tool, q_rad, goal_index)

    def camera(self, i: int, depth_m, segmentation, K, T_base_cam) -> None:
        self._call("camera", i, depth_m, segmentation, K, T_base_cam)

    def points(self, topic: str, xyz_m, labels) -> None:
        self._call("points", topic, xyz_m, labels)

    def mesh(self, topic: str, vertices_m, triangles) -> None:
        self._call("mesh", topic, vertices_m, triangles)

    def paths(self, topic: str, q_rad, ee_path_m, best_seed: int | None = None) -> None:
        self._call("paths", topic, q_rad, ee_path_m, best_seed)

    def motion(self, q_rad, dt_s: float, best_seed: int | None) -> None:
        self._call("motion", q_rad, dt_s, best_seed)

    def iterate(self, cost, terms: dict) -> None:
        self._call("iterate", cost, terms)

    def metrics(self, stage: str, summary: dict) -> None:
        self._call("metrics", stage, summary)

    def log(self, text: str, level: str) -> None:
        self._call("log", text, level)

    def flush(self) -> None:
        self._call("flush")

    def close(self, final: bool = True) -> None:
        self.end_problem(keep=True)
        self.stream.close(final)

