"""Writer processes for recordings: a `Recorder(writer="process")` hands its streams to other processes.

The MCAP and Rerun streams (`McapStream`, `RerunStream`) of such a recorder live in two writer
processes per Python process, one per stream kind (`LANES`), each started on first use and shared by
every recorder after it (so at close the two files are finished at once, not one after the other). The
planner's process only pickles each call (name and arguments, arrays copied as they are at the
call); the writer replays the calls in order, so protobuf and Arrow encoding, chunk compression and
file writes run on the other core. On two cores that is what takes recording off the planning run's
wall clock (a writer *thread* would hold the GIL for the same Python work and save nothing).

- Order and back-pressure: each call is written to its lane's pipe before the recorder's call returns
  (the Rerun lane's `set_time` and `iterate` travel with its next call: `RerunStreamProxy`), under a
  lock; the kernel holds up to `PIPE_BYTES` of calls the writer has not read yet, and a recorder that
  runs that far ahead waits at its next call.
- `close()` waits until the writer has finished the stream's file (summary, index, rename) and
  re-raises, as a `RecordingError`, any error the writer met on that stream.
- A killed planner: what it wrote is in the pipe, so the writer still reads every call the recorder
  sent, then end-of-file; it finishes every file it holds under its `.part` name (nothing of the MCAP
  is lost, of the .rrd at most the current stage's cost plot; `fmlog recordings verify` calls the
  files unfinished) and exits. Until then it share-locks each
  folder it writes into (`fmlog.outputs.hold_folder`), so no later run cleans that folder up under it.
- A dead writer: the recorder's next call raises a `RecordingError` naming the files and the exit code.

Protocol (main -> writer), one pickled tuple per frame of an 8-byte length + payload:
("open", sid, factory, args, kwargs) (a `fmlog.record.streams` factory, pickled by reference) | ("call", sid, name, args, kwargs) |
("calls", sid, [(name, args), ...]) (several calls in one frame, in order) | ("close", sid).
Writer -> main: ("closed", sid, None | (error type name, message)).
"""

from __future__ import annotations

import atexit
import os
import pickle
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record.streams import StreamFactory

_FRAME = struct.Struct("<Q")
WRITER_NICE = 19  # measured against 0 and 10 in benchmarks/bench_plan.py: 19 had the lowest overhead
PIPE_BYTES = 1 << 20  # asked of the kernel for the pipe (F_SETPIPE_SZ); its default 64 KiB stalls on images


def prestart() -> None:
    """Start this process's writers now, so their imports run beside the caller's own (`fmlog plan` calls it first)."""
    for lane in LANES:
        writer(lane)


def _send_frame(fd: int, payload: bytes) -> None:
    view = memoryview(_FRAME.pack(len(payload)) + payload)
    while view:
        view = view[os.write(fd, view):]


def _read_exact(stream, n: int) -> bytes | None:
    """n bytes from a (raw or buffered) binary stream, or None at end-of-file."""
    parts, left = [], n
    while left:
        data = stream.read(left)
        if not data:
            return None
        parts.append(data)
        left -= len(data)
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _grow_pipe(fd: int) -> None:
    try:
        import fcntl

        fcntl.fcntl(fd, 1031, PIPE_BYTES)  # F_SETPIPE_SZ (Linux); elsewhere the default size works, slower
    except (ImportError, OSError):
        pass


class WriterProcess:
    """The main side: one child process, its pipe and the feeder thread. Use `writer(lane)` to get the shared one."""

    def __init__(self, lane: str):
        self.lane = lane  # its stream kind (`LANES`), also on its command line for `ps`
        env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        self.proc = subprocess.Popen([sys.executable, "-m", "fmlog.record.writer_process", lane], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, env=env, bufsize=0)
        _grow_pipe(self.proc.stdin.fileno())
        self.owner_pid = os.getpid()
        self._lock = threading.Lock()  # one call's frame at a time on the pipe
        self._replies: dict[int, tuple | None] = {}
        self._reply_ready = threading.Condition()
        self._next_sid = 0
        self.broken: str | None = None  # why the writer can no longer be reached
        self._reader = threading.Thread(target=self._read, name="fmlog-writer-replies", daemon=True)
        self._reader.start()

    @property
    def alive(self) -> bool:
        return self.broken is None and self.proc.poll() is None

    @property
    def ours(self) -> bool:
        """Started by this process (a forked child must not write into its parent's pipe)."""
        return self.owner_pid == os.getpid()

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            head = _read_exact(out, _FRAME.size)
            body = head and _read_exact(out, _FRAME.unpack(head)[0])
            if not body:
                self._broke("it closed its reply pipe")
                return
            _, sid, error = pickle.loads(body)
            with self._reply_ready:
                self._replies[sid] = error
                self._reply_ready.notify_all()

    def _broke(self, why: str) -> None:
        with self._reply_ready:
            if self.broken is None:
                code = self.proc.poll()
                self.broken = why + (f"; it exited with code {code}" if code is not None else "")
            self._reply_ready.notify_all()

    def send(self, message: tuple) -> None:
        """Pickle `message` (its arrays as they are now) and write it to the pipe; waits while the pipe is full.

        A writer that has exited is found by the write itself (no reader left: EPIPE), so a call asks no
        `poll()` of the kernel."""
        if self.broken is not None:
            raise RecordingError(self._dead_message())
        payload = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            with self._lock:
                _send_frame(self.proc.stdin.fileno(), payload)
        except OSError as err:
            self._broke(f"the pipe to it failed ({err.strerror or err})")
            raise RecordingError(self._dead_message()) from None

    def open(self, factory: StreamFactory, args: tuple, kwargs: dict) -> int:
        with self._lock:
            self._next_sid += 1
            sid = self._next_sid
        self.send(("open", sid, factory, args, kwargs))
        return sid

    def wait_closed(self, sid: int) -> tuple | None:
        """Block until the writer has closed stream `sid`; its error (type name, message) or None."""
        with self._reply_ready:
            while sid not in self._replies:
                if self.broken is not None or self.proc.poll() is not None:
                    raise RecordingError(self._dead_message())
                self._reply_ready.wait(timeout=0.5)
            return self._replies.pop(sid)

    def _dead_message(self) -> str:
        code = self.proc.poll()
        why = self.broken or (f"it exited with code {code}" if code is not None else "it stopped answering")
        return (f"the recording writer process (pid {self.proc.pid}) is gone: {why}. The files it was writing keep "
                f"what reached them, under their .part names; `fmlog recordings salvage` recovers them")

    def shutdown(self) -> None:
        """Close the pipe and let the writer exit at end-of-file (it finishes any file still open)."""
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self._reader.join(timeout=5)
        self.proc.stdout.close()


# One writer process per stream kind: the .rrd's and the MCAP's work run on two cores at once, so the
# wait at close is the longer of the two queues, not their sum (benchmarks/bench_plan.py measures it).
LANES = ("mcap", "rerun")
_SHARED: dict[str, WriterProcess] = {}
_SHARED_LOCK = threading.Lock()


def writer(lane: str = "mcap") -> WriterProcess:
    """This process's writer for one stream kind (`LANES`), started on first use (and again if it died)."""
    if lane not in LANES:
        raise RecordingError(f"writer lane {lane!r}: allowed {', '.join(LANES)}")
    with _SHARED_LOCK:
        current = _SHARED.get(lane)
        if current is None or not current.ours or not current.alive:
            if not _SHARED:  # once: a forked child inherits the registration
                atexit.register(_shutdown_shared)
            current = _SHARED[lane] = WriterProcess(lane)
        return current


def _shutdown_shared() -> None:
    for w in list(_SHARED.values()):
        if w.ours:
            w.shutdown()


class StreamProxy:
    """Stands in for a stream built by `factory(*args, **kwargs)` in the writer process.

    `_send` forwards one call (the subclasses spell out each one of their protocol's); `path` is
    known here; `close()` waits for the writer to finish the file."""

    LANE = "mcap"  # which writer process (`LANES`) runs the stream

    def __init__(self, path: Path, factory: StreamFactory, *args, **kwargs):
        self.path = Path(path)
        self._writer = writer(self.LANE)
        self._sid = self._writer.open(factory, args, kwargs)
        self._closed = False

    def _send(self, name: str, *args) -> None:
        if self._closed:
            raise RecordingError(f"{self.path} is closed; {name} was not written")
        self._writer.send(("call", self._sid, name, args, {}))

    def begin_close(self) -> None:
        """Ask the writer to finish the file; `close()` waits for it."""
        if not self._closed:
            self._closed = True
            self._writer.send(("close", self._sid))

    def close(self) -> None:
        if self._sid is None:
            return
        self.begin_close()
        sid, self._sid = self._sid, None
        error = self._writer.wait_closed(sid)
        if error is not None:
            kind, message = error
            raise RecordingError(f"writing {self.path} failed in the writer process: {kind}: {message}")


class McapStreamProxy(StreamProxy):
    """`fmlog.record.protocol.McapSink` in the writer process (an `McapStream` there)."""

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._send("metadata", name, values)

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int) -> None:
        self._send("attachment", name, media_type, data, t_ns)

    def write(self, topic: str, schema_name: str, data: bytes, t_ns: int, problem_id: str = "") -> None:
        self._send("write", topic, schema_name, data, t_ns, problem_id)

    def encode_write(self, topic: str, schema_name: str, encode, args: tuple, t_ns: int, problem_id: str = "") -> None:
        self._send("encode_write", topic, schema_name, encode, args, t_ns, problem_id)

    def encode_write_series(self, topic: str, schema_name: str, encode, args: tuple, t_ns, problem_id: str = "") -> None:
        self._send("encode_write_series", topic, schema_name, encode, args, list(t_ns), problem_id)


class RerunStreamProxy(StreamProxy):
    """`fmlog.record.protocol.RerunSink` in the writer process (a `RerunStream` or, with
    `end_problem`, a `HeldRerun` there).

    `set_time` and `iterate`, two thirds of a plan's calls and each a few bytes, wait here and travel in
    one frame with the next other call (a stage's flush at the latest): the stream there buffers
    iterations until that flush anyway, so a killed planner's .rrd loses what it lost before, at most
    the cost plot of the stage it was in. Each frame saved is a pickle, a lock and a pipe write."""

    LANE = "rerun"
    _DEFERRED = ("set_time", "iterate")

    def __init__(self, path: Path, factory: StreamFactory, *args, **kwargs):
        self._pending: list[tuple[str, tuple]] = []
        super().__init__(path, factory, *args, **kwargs)

    def _send(self, name: str, *args) -> None:
        if self._closed:
            raise RecordingError(f"{self.path} is closed; {name} was not written")
        if name in self._DEFERRED:  # copied now, as a frame sent now would be: the caller may reuse its arrays
            if name == "iterate":
                cost, terms = args
                args = (np.array(cost, dtype=np.float64), {k: np.array(v, dtype=np.float64) for k, v in terms.items()})
            self._pending.append((name, args))
            return
        if not self._pending:
            self._writer.send(("call", self._sid, name, args, {}))
            return
        calls, self._pending = [*self._pending, (name, args)], []
        self._writer.send(("calls", self._sid, calls))

    def begin_close(self) -> None:
        if not self._closed and self._pending:
            calls, self._pending = self._pending, []
            self._writer.send(("calls", self._sid, calls))
        super().begin_close()

    def set_time(self, timeline: str, value: int) -> None:
        self._send("set_time", timeline, value)

    def new_problem(self, index: int) -> None:
        self._send("new_problem", index)

    def end_problem(self, keep: bool) -> None:
        self._send("end_problem", keep)

    def scene(self, problem) -> None:
        self._send("scene", problem)

    def ik_solutions(self, T_base_tool, q_rad, goal_index) -> None:
        self._send("ik_solutions", T_base_tool, q_rad, goal_index)

    def camera(self, i: int, depth_m, segmentation, K, T_base_cam) -> None:
        self._send("camera", i, depth_m, segmentation, K, T_base_cam)

    def points(self, topic: str, xyz_m, labels) -> None:
        self._send("points", topic, xyz_m, labels)

    def mesh(self, topic: str, vertices_m, triangles) -> None:
        self._send("mesh", topic, vertices_m, triangles)

    def paths(self, topic: str, q_rad, ee_path_m, best_seed: int | None = None) -> None:
        self._send("paths", topic, q_rad, ee_path_m, best_seed)

    def motion(self, q_rad, dt_s: float, best_seed: int | None) -> None:
        self._send("motion", q_rad, dt_s, best_seed)

    def iterate(self, cost, terms: dict) -> None:
        self._send("iterate", cost, terms)

    def metrics(self, stage: str, summary: dict) -> None:
        self._send("metrics", stage, summary)

    def log(self, text: str, level: str) -> None:
        self._send("log", text, level)

    def flush(self) -> None:
        self._send("flush")


# ---- the writer's side ----------------------------------------------------------------------------

def _hold(args: tuple) -> int | None:
    """Share-lock the folder of a stream's file (its first argument) while the stream is open: a killed
    planner's staging folder stays in use, and is not cleaned up, until this process has finished its files."""
    from fmlog.outputs import hold_folder

    try:
        return hold_folder(Path(args[0]).parent) if args else None
    except (OSError, TypeError):
        return None


def _release(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)


def _serve(inp, out_fd: int) -> None:
    """Replay framed calls from `inp` until end-of-file; reply to each close on `out_fd`."""
    streams: dict[int, object] = {}
    failed: dict[int, BaseException] = {}
    held: dict[int, int] = {}  # sid -> share lock on the folder its file is in (`fmlog.outputs.hold_folder`)
    while True:
        head = _read_exact(inp, _FRAME.size)
        body = head and _read_exact(inp, _FRAME.unpack(head)[0])
        if not body:
            break  # the recorder's process ended (or was killed): finish what is open, keep .part names
        message = pickle.loads(body)
        op, sid = message[0], message[1]
        try:
            if op == "open":
                held[sid] = _hold(message[3])
                streams[sid] = message[2](*message[3], **message[4])
            elif op == "call":
                if sid in streams and sid not in failed:
                    getattr(streams[sid], message[2])(*message[3], **message[4])
            elif op == "calls":
                if sid in streams and sid not in failed:
                    for name, args in message[2]:
                        getattr(streams[sid], name)(*args)
            elif op == "close":
                stream = streams.pop(sid, None)
                if stream is not None:  # after a failed call too: the file keeps what came before it
                    try:
                        stream.close()
                    except Exception as err:  # noqa: BLE001 - reported below, after the first error
                        failed.setdefault(sid, err)
                _release(held.pop(sid, None))
                err = failed.pop(sid, None)
                _send_frame(out_fd, pickle.dumps(("closed", sid, None if err is None else
                                                  (type(err).__name__, str(err)))))
        except Exception as err:  # noqa: BLE001 - reported to the recorder at close
            failed.setdefault(sid, err)
            if op == "close":
                _send_frame(out_fd, pickle.dumps(("closed", sid, (type(err).__name__, str(err)))))
    for stream in streams.values():
        try:
            stream.close(final=False)
        except Exception as err:  # noqa: BLE001 - nobody is left to tell but stderr
            print(f"fmlog writer: could not finish {getattr(stream, 'part', '?')}: {err}", file=sys.stderr)


def main() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the planner; the writer finishes at end-of-file
    os.nice(WRITER_NICE)  # the planner's threads first: the writer takes the cycles they leave, and catches up at close
    out_fd = os.dup(sys.stdout.fileno())
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints must not corrupt the reply pipe
    lane = sys.argv[1] if len(sys.argv) > 1 else ""
    # the lane's stream imports (mcap + protobuf, or rerun), before the first recorder needs them:
    # `prestart` overlaps them with the caller's own imports
    if lane in ("", "mcap"):
        import fmlog.record.mcap_stream  # noqa: F401
    if lane in ("", "rerun"):
        import fmlog.record.rerun_stream  # noqa: F401
        import fmlog.record.rrd_filter  # noqa: F401
    _serve(sys.stdin.buffer, out_fd)


if __name__ == "__main__":
    main()
