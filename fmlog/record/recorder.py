"""`Recorder`: the pipeline's one writer; every stage result goes to MCAP and Rerun through it.

One recorder per run writes `run_dir/<name>.mcap` (protobuf, for analysis) and
`run_dir/<name>.rrd` (for the Rerun viewer) under the same topic names (see `TOPICS`). Messages
carry the run id and the current problem id (`set_problem`). `rrd="failures"` keeps in the .rrd
only the problems the pipeline ends as failed (`end_problem`), `rrd="none"` writes no .rrd
(`fmlog.record.rrd_filter`). `NullRecorder` has the same API and does nothing, for overhead
measurements and for runs that record nothing.

The recorder stamps, validates and orders every message in the caller's thread; the encoding
(protobuf, Arrow), compression and file writes happen in its two streams, which run here
(`writer="inline"`) or in a writer process beside the planner (`writer="process"`, what `fmlog plan`
uses; `fmlog.record.writer_process`). MCAP messages reach the stream as an encoder and its
arguments, so either way the bytes are built where the stream runs.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import time
import uuid
from pathlib import Path

import numpy as np

import fmlog
from fmlog.errors import RecordingError
from fmlog.record import schema as own
from fmlog.record import topics as tp
from fmlog.record.protocol import McapSink, RerunSink
from fmlog.revision import git_revision

WRITERS = ("inline", "process")


def _shape(name: str, arr, ndim: int, last: int | None = None) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != ndim or (last is not None and a.shape[-1] != last):
        want = f"{ndim}-D" + (f" with last axis {last}" if last is not None else "")
        raise RecordingError(f"{name} has shape {a.shape}; expected {want}")
    return a


class Recorder:
    """Writes one run. Use as a context manager; see the module docstring and `TOPICS`.
    Implements `fmlog.record.protocol.RecorderProtocol` (the type a pipeline's `rec` has).

    metadata: resolved config, seeds, ... (JSON-able); version, git revision and run id are added.
    compression: MCAP chunk compression, "lz4" (default: a fraction of zstd's CPU time) | "zstd" | "none".
    rrd: which problems the .rrd holds, "all" | "failures" | "none" (`fmlog.record.rrd_filter`);
    rerun=False is rrd="none". The choice is added to the metadata under "rrd".
    writer: where the two files are encoded and written: "inline" (in this thread) or "process" (a
    writer process shared by this process's recorders, `fmlog.record.writer_process`: the encoding
    runs on another core, which is what takes recording off a planning run's wall clock; `close()`
    waits for the files). Messages are stamped, validated and ordered here either way.
    expect_motion: the run ends with `motion` (a planning run): the .rrd's blueprint opens on the
    motion's timeline from the start, instead of being sent again when the file closes.
    """

    def __init__(self, run_dir, name: str = "run", metadata: dict | None = None, mcap: bool = True,
                 rerun: bool = True, compression: str = "lz4", rerun_recording: str | None = None,
                 rrd: str = "all", writer: str = "inline", expect_motion: bool = False):
        from fmlog.record.rrd_filter import check_rrd

        rrd = check_rrd(rrd) if rerun else "none"
        if writer not in WRITERS:
            raise RecordingError(f"Recorder.writer = {writer!r}: allowed {', '.join(WRITERS)}")
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        meta = dict(metadata or {})
        self.run = str(meta.pop("run_id", None) or
                       f"{name}-{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:6]}")
        self.metadata = {"run": self.run, "fmlog_version": fmlog.__version__, "git_revision": git_revision(),
                         "created": _dt.datetime.now(_dt.timezone.utc).isoformat(), **meta, "rrd": rrd}
        self.problem_id = ""
        self._stage_index, self._stage = 0, ""
        self._stage_t0, self._stage_rows = 0.0, 0
        self._opt_iter, self._opt_index, self._last_local = 0, 0, None
        self._problem_index, self._problem_first, self._problem_step = 0, 1, 1
        self._last_t = 0
        self._closed = False
        self._held = None
        for existing in (self.run_dir / f"{name}.mcap", self.run_dir / f"{name}.rrd"):
            if existing.exists():
                raise RecordingError(f"{existing} exists; pick another run name or directory")
        from fmlog.record import streams

        if writer == "process":  # the streams are built, and mcap / rerun imported, in the writer process only
            from fmlog.record.writer_process import McapStreamProxy, RerunStreamProxy

            def build(path: Path, factory: streams.StreamFactory, *args, **kwargs):
                proxy = McapStreamProxy if path.suffix == ".mcap" else RerunStreamProxy
                return proxy(path, factory, path, *args, **kwargs)
        else:
            def build(path: Path, factory: streams.StreamFactory, *args, **kwargs):
                return factory(path, *args, **kwargs)
        self._mcap: McapSink | None = None
        self._rerun: RerunSink | None = None
        if mcap:
            self._mcap = build(self.run_dir / f"{name}.mcap", streams.mcap_stream, self.run, compression=compression)
            self._mcap.metadata("fmlog", {k: v if isinstance(v, str) else json.dumps(v, default=str)
                                          for k, v in self.metadata.items()})
        if rrd != "none":
            factory = streams.held_rerun_stream if rrd == "failures" else streams.rerun_stream
            self._rerun = build(self.run_dir / f"{name}.rrd", factory, self.run, self.metadata, rerun_recording,
                                flush_stages=writer == "process", expect_motion=expect_motion)
            self._rerun.set_time(tp.TIMELINE_STAGE, 0)
            if rrd == "failures":
                self._held = self._rerun

    # ---- plumbing ---------------------------------------------------------------------------
    @property
    def paths(self) -> list[Path]:
        return [s.path for s in (self._mcap, self._rerun) if s is not None]

    def _now(self) -> int:
        self._last_t = max(time.time_ns(), self._last_t + 1)
        return self._last_t

    def _write(self, topic: str, schema_name: str, encode, *args, t_ns: int | None = None) -> None:
        """One MCAP message: the bytes of encode(*args), built where the stream runs (`writer`)."""
        if self._closed:
            raise RecordingError(f"recorder of run {self.run} is closed; {topic} was not written")
        if self._mcap is not None:
            self._mcap.encode_write(topic, schema_name, encode, args, self._now() if t_ns is None else t_ns,
                                    self.problem_id)

    def _write_series(self, topic: str, schema_name: str, encode, args: tuple, t_ns: list[int]) -> None:
        """MCAP messages at log times t_ns: the byte strings encode(*args) returns, built in one call where
        the stream runs (`McapSink.encode_write_series`)."""
        if self._closed:
            raise RecordingError(f"recorder of run {self.run} is closed; {topic} was not written")
        if self._mcap is not None:
            self._mcap.encode_write_series(topic, schema_name, encode, args, t_ns, self.problem_id)

    def _bundle(self, topic: str, attrs: dict | None, arrays: dict) -> None:
        if self._mcap is not None:
            self._write(topic, own.ARRAY_BUNDLE, own.encode_bundle, self.run, self.problem_id, attrs, arrays)

    # ---- API ----------------------------------------------------------------------------------
    @contextlib.contextmanager
    def stage(self, name: str):
        """Advance the `stage` timeline; time the stage once, then flush.

        A /metrics row of stage `name` written inside carries the stage's `wall_time_s` (so far) and
        `stage_index`; a stage that writes no row of its own gets one with just those two."""
        self._stage_index += 1
        prev, self._stage = self._stage, name
        outer = (self._stage_t0, self._stage_rows)
        self._stage_t0, self._stage_rows = time.perf_counter(), 0
        if self._rerun is not None:
            self._rerun.set_time(tp.TIMELINE_STAGE, self._stage_index)
        try:
            yield self
        finally:
            if self._stage_rows == 0:
                self.metrics(name, {})
            self._stage = prev
            self._stage_t0, self._stage_rows = outer
            self.flush()

    def number_problems(self, first: int, step: int = 1) -> None:
        """Number this recorder's problems first, first + step, ... on the `problem` timeline (shards of
        one run interleave their numbers so the run's problems do not collide in the viewer)."""
        if first < 1 or step < 1:
            raise RecordingError(f"number_problems(first={first}, step={step}): both must be >= 1")
        self._problem_first, self._problem_step = int(first), int(step)

    def set_problem(self, problem_id: str):
        """Subsequent messages carry `problem_id`; as a context manager, restores the previous on exit."""
        prev, self.problem_id = self.problem_id, str(problem_id)
        self._problem_index = self._problem_index + self._problem_step if self._problem_index else self._problem_first
        if self._rerun is not None:
            self._rerun.new_problem(self._problem_index)
        return _Restore(self, prev)

    def end_problem(self, failed: bool) -> None:
        """The pipeline's word on the problem `set_problem` started: with rrd="failures" its Rerun calls
        (held since then) are written if it `failed`, else dropped; a no-op for "all" and "none"."""
        if self._held is not None:
            self._held.end_problem(keep=bool(failed))

    def scene(self, problem) -> None:
        """The problem's scene (per problem in Rerun, on the `problem` timeline): /scene/problem, /scene/obstacles, /scene/robot (start), /scene/goal."""
        from fmlog.record import foxglove as fx

        attrs = {"env": problem.env, "seed": problem.seed, "version": problem.version,
                 "problem_id": problem.problem_id,
                 "obstacles": [{"kind": o.kind, "size_m": list(o.size_m), "position_m": list(o.position_m),
                                "quat_wxyz": list(o.quat_wxyz), "name": o.name} for o in problem.obstacles]}
        arrays = {"start_rad": np.asarray(problem.start_rad)}
        if problem.goal_rad is not None:
            arrays["goal_rad"] = np.asarray(problem.goal_rad)
        if problem.goal_pose is not None:
            attrs["goal_pose"] = problem.goal_pose.as_list()
        self._bundle(tp.SCENE_PROBLEM, attrs, arrays)
        if self._mcap is not None:
            t = self._now()
            self._write(tp.SCENE_OBSTACLES, "foxglove.SceneUpdate", fx.serialized, fx.obstacles_update,
                        problem.obstacles, t, t_ns=t)
            robots = [(tp.SCENE_ROBOT, problem.start_rad, (1.0, 0.55, 0.0, 1.0))]
            if problem.goal_rad is not None:
                robots.append((tp.SCENE_GOAL, problem.goal_rad, (0.3, 0.85, 0.45, 0.4)))
            for topic, q, rgba in robots:
                q = np.asarray(q, dtype=float)
                self._write(topic, "foxglove.SceneUpdate", fx.serialized, fx.robot_update, topic.rsplit("/", 1)[1],
                            q, t, rgba, {"q_rad": q.tolist()}, t_ns=t)
        if self._rerun is not None:
            self._rerun.scene(problem)

    def ik_solutions(self, T_base_tool, q_rad, goal_index, position_error_m, rotation_error_rad,
                     attrs: dict | None = None) -> None:
        """The IK stage of a pose goal: the asked pose T_base_tool (4, 4) [m], its distinct collision-free
        solutions q_rad (M, 6) [rad] with their errors (M,) [m], [rad], and goal_index (G,) int: which
        solutions the planner aims at. MCAP: /ik/result (arrays) + /ik/solutions (a robot per solution);
        Rerun: /ik/solutions/<m> robots (goals opaque) and the pose's axes."""
        from fmlog.record import foxglove as fx

        T = _shape("T_base_tool", T_base_tool, 2, 4).astype(np.float64)
        q = _shape("q_rad", q_rad, 2, 6).astype(np.float64)
        goals = np.asarray(goal_index, dtype=np.int64)
        self._bundle(tp.IK_RESULT, dict(attrs or {}), {
            "T_base_tool": T, "q_rad": q, "goal_index": goals,
            "position_error_m": np.asarray(position_error_m, dtype=np.float64),
            "rotation_error_rad": np.asarray(rotation_error_rad, dtype=np.float64)})
        if self._mcap is not None:
            t = self._now()
            for m, qm in enumerate(q):
                rgba = (0.25, 0.6, 1.0, 0.9) if m in goals else (0.6, 0.6, 0.7, 0.25)
                self._write(tp.IK_SOLUTIONS, "foxglove.SceneUpdate", fx.serialized, fx.robot_update, f"ik_{m}", qm, t,
                            rgba, {"q_rad": qm.tolist(), "goal": bool(m in goals)}, t_ns=t)
        if self._rerun is not None:
            self._rerun.ik_solutions(T, q, goals)

    def camera(self, i: int, depth_m, segmentation, K, T_base_cam) -> None:
        """depth_m (H, W) float32 [m], segmentation (H, W) class ids 0..255 (SEGMENTATION_CLASSES), K (3, 3), T_base_cam (4, 4)."""
        from fmlog.record import foxglove as fx

        depth_m = _shape("depth_m", depth_m, 2).astype(np.float32, copy=False)
        segmentation = _shape("segmentation", segmentation, 2)
        if segmentation.size and (segmentation.min() < 0 or segmentation.max() > 255):
            raise RecordingError(f"camera {i}: segmentation class ids {segmentation.min()}..{segmentation.max()}; "
                                 "allowed 0..255 (8UC1; fmlog's are SEGMENTATION_CLASSES 0, 1, 2)")
        segmentation = segmentation.astype(np.uint8, copy=False)
        if self._mcap is not None:
            t, frame = self._now(), f"camera_{int(i)}"
            h, w = depth_m.shape
            self._write(tp.camera_topic(i, "pose"), "foxglove.FrameTransform", fx.serialized, fx.frame_transform,
                        np.asarray(T_base_cam), fx.BASE_FRAME, frame, t, t_ns=t)
            self._write(tp.camera_topic(i, "calibration"), "foxglove.CameraCalibration", fx.serialized, fx.calibration,
                        np.asarray(K), w, h, frame, t, t_ns=t)
            self._write(tp.camera_topic(i, "depth"), "foxglove.RawImage", fx.serialized, fx.image, depth_m, frame, t, t_ns=t)
            self._write(tp.camera_topic(i, "segmentation"), "foxglove.RawImage", fx.serialized, fx.image, segmentation,
                        frame, t, t_ns=t)
        if self._rerun is not None:
            self._rerun.camera(i, depth_m, segmentation, K, T_base_cam)

    def points(self, topic: str, xyz_m, labels, camera: int | None = None) -> None:
        """xyz_m (N, 3) float32 [m] base frame, labels (N,) int (1 robot, 0 obstacle).

        camera: the cloud of one camera only; written to `<topic>/<camera>`."""
        from fmlog.record import foxglove as fx

        xyz_m = _shape("xyz_m", xyz_m, 2, 3).astype(np.float32, copy=False)
        labels = _shape("labels", labels, 1)
        if len(labels) != len(xyz_m):
            raise RecordingError(f"{topic}: {len(labels)} labels for {len(xyz_m)} points")
        topic = topic if camera is None else f"{topic}/{int(camera)}"
        if self._mcap is not None:
            t = self._now()
            self._write(topic, "foxglove.PointCloud", fx.serialized, fx.point_cloud, xyz_m, np.asarray(labels),
                        fx.BASE_FRAME, t, t_ns=t)
        if self._rerun is not None:
            self._rerun.points(topic, xyz_m, labels)

    def mesh(self, topic: str, vertices_m, triangles) -> None:
        """vertices_m (V, 3) [m], triangles (F, 3) int vertex indices."""
        from fmlog.record import foxglove as fx

        vertices_m, triangles = _shape("vertices_m", vertices_m, 2, 3), _shape("triangles", triangles, 2, 3)
        if self._mcap is not None:
            t = self._now()
            self._write(topic, "foxglove.SceneUpdate", fx.serialized, fx.mesh_update, "mesh", vertices_m, triangles, t,
                        t_ns=t)
        if self._rerun is not None:
            self._rerun.mesh(topic, vertices_m, triangles)

    def trajectories(self, topic: str, q_rad, ee_path_m=None, **attrs) -> None:
        """q_rad (S, T, D) float32 [rad]; ee_path_m (S, T, 3) [m] or None (drawn from FK in Rerun)."""
        q_rad = _shape("q_rad", q_rad, 3)
        arrays = {"q_rad": q_rad} if ee_path_m is None else {"q_rad": q_rad, "ee_path_m": _shape("ee_path_m", ee_path_m, 3, 3)}
        self._bundle(topic, attrs, arrays)
        if self._rerun is not None:
            best = attrs.get("best_seed")
            self._rerun.paths(topic, q_rad, ee_path_m, None if best is None else int(best))

    def iterate(self, iteration: int, cost, terms: dict | None = None, q_rad=None, ee_path_m=None) -> None:
        """One optimizer iteration: cost (S,), terms {name: (S,)}, optional q (S, T, D) / ee (S, T, 3).

        `opt_iter` counts every call of the run (unique); `iteration` is the local one. A local
        iteration not above the previous one starts a new optimization (`optimization` attr)."""
        terms = dict(terms or {})
        if self._last_local is not None and iteration <= self._last_local:
            self._opt_index += 1
        self._last_local = int(iteration)
        self._opt_iter += 1
        arrays = {"cost": np.asarray(cost), **{f"term/{k}": np.asarray(v) for k, v in terms.items()}}
        if q_rad is not None:
            arrays["q_rad"] = _shape("q_rad", q_rad, 3)
        if ee_path_m is not None:
            arrays["ee_path_m"] = _shape("ee_path_m", ee_path_m, 3, 3)
        self._bundle(tp.OPTIMIZE_ITERATE, {"iteration": int(iteration), "opt_iter": self._opt_iter,
                                           "optimization": self._opt_index, "stage": self._stage}, arrays)
        if self._rerun is not None:
            self._rerun.set_time(tp.TIMELINE_OPT_ITER, self._opt_iter)
            self._rerun.set_time(tp.TIMELINE_OPT_ITER_LOCAL, int(iteration))
            self._rerun.iterate(cost, terms)
            if q_rad is not None or ee_path_m is not None:
                self._rerun.paths(f"{tp.OPTIMIZE_ITERATE}/paths", q_rad, ee_path_m)

    def motion(self, q_rad, dt_s: float, seeds_rad=None, trajectories_rad=None, feasible=None,
               best_seed: int | None = None) -> None:
        """A plan for the viewers: the robot moving along q_rad (T, D) [rad], waypoints dt_s [s] apart, and
        its candidates, seeds_rad / trajectories_rad (S, T, D) [rad] with feasible (S,) bool and best_seed.

        MCAP: /robot/frames, one foxglove.FrameTransforms per waypoint (base_link -> every URDF link and
        tool0) at log times dt_s apart from now; /robot/links, the capsules as frame-locked entities of
        those frames; the URDF as attachment `ur5e.urdf`; /seed/lines and /optimize/lines, one line-strip
        entity per seed. Rerun: /robot/links/<link> on the `trajectory_time` timeline, /robot/joints."""
        from fmlog.record import foxglove as fx
        from fmlog.robot import load_ur5e

        q = _shape("q_rad", q_rad, 2, 6).astype(np.float64)
        if not (isinstance(dt_s, (int, float)) and dt_s > 0):
            raise RecordingError(f"motion: dt_s = {dt_s!r}; must be a positive number of seconds")
        candidates = [(t, _shape(name, a, 3, 6)) for t, name, a in ((tp.SEED_LINES, "seeds_rad", seeds_rad),
                                                                    (tp.OPTIMIZE_LINES, "trajectories_rad", trajectories_rad))
                      if a is not None]
        S = len(candidates[-1][1]) if candidates else 0
        ok = np.zeros(S, dtype=bool) if feasible is None else np.asarray(feasible, dtype=bool).reshape(-1)
        if len(ok) != S:
            raise RecordingError(f"motion: {len(ok)} feasibility flags for {S} seeds")
        if self._mcap is not None:
            t0 = self._now()
            step_ns = int(round(dt_s * 1e9))
            self._mcap.attachment(tp.URDF_ATTACHMENT, "application/xml", load_ur5e().urdf_path.read_bytes(), t0)
            self._write(tp.ROBOT_LINKS, "foxglove.SceneUpdate", fx.serialized, fx.robot_links_update, "robot", t0,
                        (1.0, 0.55, 0.0, 1.0), {"best_seed": -1 if best_seed is None else int(best_seed)}, t_ns=t0)
            times = [t0 + k * step_ns for k in range(len(q))]
            # the kinematics of the frames and of the tool paths runs in the encoders (the writer process)
            self._write_series(tp.ROBOT_FRAMES, "foxglove.FrameTransforms", fx.serialized_series,
                               (fx.robot_frames_series, q, fx.BASE_FRAME, times), times)
            for topic, qs in candidates:
                result = topic == tp.OPTIMIZE_LINES
                rgba = [(0.2, 0.85, 0.35, 1.0) if (result and f) else (0.95, 0.35, 0.3, 0.8) if result else
                        (0.7, 0.7, 0.75, 0.7) for f in ok]
                width = np.where(np.arange(len(qs)) == (-1 if best_seed is None else best_seed), 5.0, 2.0)
                meta = [{"seed": s, "feasible": bool(ok[s]), "best": s == best_seed} for s in range(len(qs))]
                self._write(topic, "foxglove.SceneUpdate", fx.serialized, fx.tool_lines_update, topic.split("/")[1],
                            qs, t0, rgba, meta, width, t_ns=t0)
            self._last_t = max(self._last_t, t0 + (len(q) - 1) * step_ns)  # log times stay in file order
        if self._rerun is not None:
            self._rerun.motion(q, float(dt_s), None if best_seed is None else int(best_seed))

    def arrays(self, topic: str, attrs: dict | None = None, **arrays) -> None:
        """A generic bundle of named numpy arrays + JSON-able attrs (MCAP only)."""
        self._bundle(topic, attrs, arrays)

    def metrics(self, stage: str, summary: dict) -> None:
        """One /metrics row: run, stage, problem_id and the flat scalars of `summary`."""
        bad = {k: type(v).__name__ for k, v in summary.items() if not isinstance(v, (bool, int, float, str, np.number))}
        if bad:
            raise RecordingError(f"metrics of stage {stage!r} must be flat scalars; got {bad}")
        if stage == self._stage:
            self._stage_rows += 1
            summary = {**summary, "wall_time_s": time.perf_counter() - self._stage_t0, "stage_index": self._stage_index}
        if self._mcap is not None:
            self._write(tp.METRICS, own.METRICS, own.encode_metrics, self.run, self.problem_id, stage, summary)
        if self._rerun is not None:
            self._rerun.metrics(stage, summary)

    def log(self, text: str, level: str = "INFO") -> None:
        from fmlog.record import foxglove as fx

        if self._mcap is not None:
            t = self._now()
            self._write(tp.LOG, "foxglove.Log", fx.serialized, fx.log, text, level, self.run, t, t_ns=t)
        if self._rerun is not None:
            self._rerun.log(text, level)

    def flush(self) -> None:
        if self._rerun is not None:
            self._rerun.flush()

    def close(self) -> None:
        """Finish both files (index, footer) and rename them from `.part`. Idempotent."""
        if self._closed:
            return
        self._closed = True
        errors = []
        if self._rerun is not None:  # the .rrd first: its digest goes into the MCAP (verify cross-checks it)
            try:
                self._rerun.close()
            except RecordingError as err:  # finish the MCAP before saying so
                errors.append(err)
            else:
                if self._mcap is not None and Path(self._rerun.path).is_file():
                    from fmlog.record.rrd_check import rrd_digest

                    self._mcap.metadata(tp.RRD_DIGEST_METADATA, rrd_digest(self._rerun.path))
        if self._mcap is not None:
            try:
                self._mcap.close()
            except RecordingError as err:
                errors.append(err)
        if errors:
            raise errors[0]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class _Restore:
    def __init__(self, rec, prev: str):
        self.rec, self.prev = rec, prev

    def __enter__(self):
        return self.rec

    def __exit__(self, *exc):
        self.rec.problem_id = self.prev
        return False


class NullRecorder:
    """Same API as `Recorder` (`fmlog.record.protocol.RecorderProtocol`); records nothing."""

    run = "null"
    problem_id = ""
    paths: list = []

    def __init__(self, *args, **kwargs):
        pass

    @contextlib.contextmanager
    def stage(self, name: str):
        yield self

    def set_problem(self, problem_id: str):
        return _Restore(self, self.problem_id)

    def number_problems(self, first: int, step: int = 1) -> None: ...
    def end_problem(self, failed: bool) -> None: ...

    def scene(self, problem) -> None: ...
    def ik_solutions(self, T_base_tool, q_rad, goal_index, position_error_m, rotation_error_rad, attrs=None) -> None: ...
    def camera(self, i, depth_m, segmentation, K, T_base_cam) -> None: ...
    def points(self, topic, xyz_m, labels, camera=None) -> None: ...
    def mesh(self, topic, vertices_m, triangles) -> None: ...
    def trajectories(self, topic, q_rad, ee_path_m=None, **attrs) -> None: ...
    def iterate(self, iteration, cost, terms=None, q_rad=None, ee_path_m=None) -> None: ...
    def motion(self, q_rad, dt_s, seeds_rad=None, trajectories_rad=None, feasible=None, best_seed=None) -> None: ...
    def arrays(self, topic, attrs=None, **arrays) -> None: ...
    def metrics(self, stage, summary) -> None: ...
    def log(self, text, level="INFO") -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
