"""`fmlog replay SESSION_DIR`: re-run a lockstep session from its folder and compare bit for bit.

The problem and config come from the folder (problem.json, config.json); the session runs again,
recording nothing, and every tick's batch, plan and command, its event and the whole executed motion
are compared with the recording's `/session/tick` and `/session/result` messages. A realtime session
depends on the planner's wall clock and is not replayable bit for bit (it is re-run and compared all
the same; the report says which clock it was).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass
class SessionReplay:
    identical: bool
    clock: str
    ticks: int
    ticks_identical: int
    executed_identical: bool
    first_difference: str
    max_abs_diff_rad: float
    time_s: float

    def summary(self) -> dict:
        return dict(self.__dict__)


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a, b)


def replay_session(session_dir) -> SessionReplay:
    from fmlog.record import read_arrays
    from fmlog.record import topics as tp
    from fmlog.record.session_recorder import NullSessionRecorder
    from fmlog.errors import RecordingError
    from fmlog.session.loop import run_session
    from fmlog.session.run_dir import load_session_dir

    problem, config = load_session_dir(session_dir)
    mcap = recording_path_candidates(session_dir)
    if not mcap:
        raise RecordingError(f"{session_dir}: no session.mcap")
    recorded = read_arrays(mcap, tp.SESSION_TICK)
    final = read_arrays(mcap, tp.SESSION_RESULT)
    if not final:
        raise RecordingError(f"{session_dir}: no {tp.SESSION_RESULT} message; the session did not finish")
    t0 = time.perf_counter()
    again = run_session(problem, config, NullSessionRecorder())
    same_ticks, first, diff = 0, "", 0.0
    for b, tick in zip(recorded, again.ticks):
        a = b.arrays
        ok = (b.attrs["event"] == tick.event and _same(a["q_rad"], tick.q_rad) and _same(a["command_rad"], tick.command_rad)
              and _same(a.get("seeds_rad"), tick.seeds_rad) and _same(a.get("plan_rad"), tick.plan_rad))
        same_ticks += ok
        if not ok and not first:
            first = f"tick {tick.index} (t = {tick.t_s:.2f} s): recorded {b.attrs['event']}, replayed {tick.event}"
    ex = final[-1].arrays["executed_rad"]
    executed_same = _same(ex, again.executed_rad)
    if ex.shape == again.executed_rad.shape:
        diff = float(np.max(np.abs(ex - again.executed_rad)))
    else:
        diff = float("inf")
        first = first or f"executed {ex.shape} recorded, {again.executed_rad.shape} replayed"
    identical = executed_same and same_ticks == len(recorded) == len(again.ticks)
    return SessionReplay(identical, config.clock, len(recorded), same_ticks, executed_same, first, diff,
                         time.perf_counter() - t0)


def recording_path_candidates(session_dir):
    """The session's MCAP file by the one-file-per-recording rule."""
    from fmlog.record.files import recording_files

    return [p for p in recording_files(session_dir) if p.suffix == ".mcap"]
