"""The recording of one closed-loop session: `<dir>/session.mcap` + `session.rrd` on a `session_time` timeline.

What `fmlog.session.loop.run_session` hands over, tick by tick: the true moving obstacles and the
robot at every executed waypoint (TRAJECTORY_DT_S apart), each tick's depth image, labelled cloud,
reconstructed mesh, seeds (the batch, remainder first), the chosen command, events (replan, keep,
stop, hold, contact, drop-in placed, goal reached) and latencies, and at the end the whole executed
motion and the session's `/metrics` row (stage "session", what `fmlog tables` reads). MCAP messages
carry the session time as their log time (ns from the session's start), so Foxglove plays the session
at its own pace; the .rrd's blueprint opens on the 3-D scene with the session_time scrubber. The
streams are the recorder's own (`McapStream`, `RerunStream`, written inline: a session records a few
hundred messages a second at most).
"""

from __future__ import annotations

import json
import time
import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

import fmlog
from fmlog.errors import RecordingError
from fmlog.record import foxglove as fx
from fmlog.record import schema as own
from fmlog.record import topics as tp
from fmlog.record.mcap_stream import McapStream
from fmlog.record.rerun_stream import OBSTACLE_RGBA, ROBOT_RGBA, RerunStream
from fmlog.revision import git_revision
from fmlog.robot import load_ur5e

MOVING_RGBA = (230, 70, 60, 230)
SEED_RGBA = (150, 150, 170, 120)
PLAN_RGBA = (40, 220, 90, 255)
EXECUTED_RGBA = (255, 140, 0, 255)
EVENT_LEVEL = {"replan": "DEBUG", "keep": "INFO", "hold": "INFO", "stop": "WARN", "contact": "ERROR",
               "drop-in": "WARN", "goal": "INFO"}


def session_blueprint() -> rrb.Blueprint:
    """3-D scene (robot, true obstacles, cloud, plan, seeds) | depth image over latency and events; session_time."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="session", origin="/",
                              contents=[f"{tp.SCENE}/**", f"{tp.SESSION}/**", f"{tp.PERCEPTION}/**", f"{tp.CAMERA}/**",
                                        f"- {tp.camera_topic(0, 'depth')}", f"- {tp.camera_topic(0, 'segmentation')}"],
                              eye_controls=rrb.archetypes.EyeControls3D(position=(1.35, -1.25, 1.05),
                                                                        look_target=(0.0, 0.0, 0.3),
                                                                        eye_up=(0.0, 0.0, 1.0))),
            rrb.Vertical(
                rrb.Spatial2DView(name="camera depth", origin=f"{tp.CAMERA}/0", contents=["$origin/depth"]),
                rrb.TimeSeriesView(name="latency per tick [s]", origin=tp.SESSION_LATENCY,
                                   plot_legend=rrb.PlotLegend(corner="LeftTop", visible=True)),
                rrb.TextLogView(name="events", origin=tp.SESSION_EVENTS),
                row_shares=[2, 2, 2]),
            column_shares=[3, 2]),
        rrb.TimePanel(state="expanded", timeline=tp.TIMELINE_SESSION),
        collapse_panels=True)


class _SessionRerun(RerunStream):
    """The RerunStream with the session's blueprint (sent once) and the session_time timeline."""

    def _send_blueprint(self) -> None:
        if self._blueprint_cameras < 0:
            self._blueprint_cameras = 1
            self.rec.send_blueprint(session_blueprint())

    def at(self, t_s: float) -> None:
        self.rec.set_time(tp.TIMELINE_SESSION, duration=float(t_s))

    def obstacles(self, path: str, obstacles, rgba) -> None:
        """The primitives by kind under path/<kind>s (cleared when a kind has none)."""
        for kind in ("box", "cylinder", "sphere"):
            sel = [o for o in obstacles if o.kind == kind]
            sub = f"{path}/{kind}es" if kind == "box" else f"{path}/{kind}s"
            if not sel:
                self.rec.log(sub, rr.Clear(recursive=False))
                continue
            centers = [o.position_m for o in sel]
            quats = [rr.Quaternion(xyzw=[*o.quat_wxyz[1:], o.quat_wxyz[0]]) for o in sel]
            kw = dict(centers=centers, colors=[rgba] * len(sel), labels=[o.name for o in sel], fill_mode="solid",
                      show_labels=False)
            if kind == "box":
                arch = rr.Boxes3D(sizes=[o.size_m for o in sel], quaternions=quats, **kw)
            elif kind == "cylinder":
                arch = rr.Cylinders3D(lengths=[o.size_m[1] for o in sel], radii=[o.size_m[0] for o in sel],
                                      quaternions=quats, **kw)
            else:
                arch = rr.Ellipsoids3D(radii=[[o.size_m[0]] * 3 for o in sel], **kw)
            self.rec.log(sub, arch)

    def robot(self, path: str, q_rad) -> None:
        self._robot(path, q_rad, ROBOT_RGBA)

    def strips(self, path: str, paths_m, rgba, radius: float) -> None:
        self.rec.log(path, rr.LineStrips3D(list(paths_m), radii=radius, colors=[rgba] * len(paths_m)))

    def event(self, text: str, level: str) -> None:
        self.rec.log(tp.SESSION_EVENTS, rr.TextLog(text, level=level))

    def latency(self, values: dict) -> None:
        for k, v in values.items():
            self.rec.log(f"{tp.SESSION_LATENCY}/{k}", rr.Scalars(float(v)))


class SessionRecorder:
    """Writes one session into `run_dir` (`name`.mcap + `name`.rrd; rrd=False: MCAP only)."""

    def __init__(self, run_dir, name: str = "session", metadata: dict | None = None, rrd: bool = True,
                 compression: str = "lz4"):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        meta = dict(metadata or {})
        self.run = str(meta.pop("run_id", None) or f"{name}-{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:6]}")
        self.metadata = {"run": self.run, "fmlog_version": fmlog.__version__, "git_revision": git_revision(), **meta,
                         "rrd": "all" if rrd else "none"}
        for existing in (self.run_dir / f"{name}.mcap", self.run_dir / f"{name}.rrd"):
            if existing.exists():
                raise RecordingError(f"{existing} exists; pick another run name or directory")
        self.problem_id = ""
        self._t_ns = 0
        self._closed = False
        self._mcap = McapStream(self.run_dir / f"{name}.mcap", self.run, compression=compression)
        self._mcap.metadata("fmlog", {k: v if isinstance(v, str) else json.dumps(v, default=str)
                                      for k, v in self.metadata.items()})
        self._rr = _SessionRerun(self.run_dir / f"{name}.rrd", self.run, self.metadata) if rrd else None
        self._trail: list[np.ndarray] = []

    @property
    def paths(self) -> list[Path]:
        return [s.path for s in (self._mcap, self._rr) if s is not None]

    # ---- plumbing --------------------------------------------------------------------------------
    def _at(self, t_s: float) -> int:
        """Set the session time: MCAP log time (ns, monotonic) and the Rerun timeline."""
        self._t_ns = max(int(round(float(t_s) * 1e9)), self._t_ns + 1)
        if self._rr is not None:
            self._rr.at(t_s)
        return self._t_ns

    def _write(self, topic: str, schema_name: str, data: bytes) -> None:
        if self._closed:
            raise RecordingError(f"session recorder of run {self.run} is closed; {topic} was not written")
        self._t_ns += 1
        self._mcap.write(topic, schema_name, data, self._t_ns, self.problem_id)

    def arrays(self, topic: str, attrs: dict | None = None, **arrays) -> None:
        self._write(topic, own.ARRAY_BUNDLE, own.encode_bundle(self.run, self.problem_id, attrs, arrays))

    def metrics(self, stage: str, summary: dict) -> None:
        self._write(tp.METRICS, own.METRICS, own.encode_metrics(self.run, self.problem_id, stage, summary))
        if self._rr is not None:
            self._rr.metrics(stage, summary)

    def event(self, t_s: float, kind: str, text: str) -> None:
        self._at(t_s)
        level = EVENT_LEVEL.get(kind, "INFO")
        self._write(tp.SESSION_EVENTS, "foxglove.Log", fx.serialized(fx.log, f"{kind}: {text}", level, self.run, self._t_ns))
        if self._rr is not None:
            self._rr.event(f"t = {t_s:.2f} s  {kind}: {text}", level)

    # ---- what the loop hands over ------------------------------------------------------------------
    def start(self, problem, config, camera) -> None:
        """The static scene, the problem (with its motions), the config and the camera, at t = 0."""
        from fmlog.configs import to_dict
        from fmlog.scene.io import problem_to_dict

        self.problem_id = problem.problem_id
        self._camera = {"K": np.asarray(camera.K), "T_base_cam": np.asarray(camera.T_base_cam)}
        self._at(0.0)
        self.arrays(tp.SESSION_CONFIG, {"problem": problem_to_dict(problem), "config": to_dict(config),
                                        "problem_id": problem.problem_id},
                    K=np.asarray(camera.K), T_base_cam=np.asarray(camera.T_base_cam))
        self._write(tp.SCENE_OBSTACLES, "foxglove.SceneUpdate", fx.serialized(fx.obstacles_update, problem.obstacles, self._t_ns))
        if self._rr is not None:
            self._rr.scene(problem)
            self._rr.rec.log(tp.SCENE_ROBOT, rr.Clear(recursive=True))  # the moving robot is /session/robot
            self._rr.rec.log(tp.SESSION_CONFIG, rr.TextDocument("```json\n" + json.dumps(
                {"problem_id": problem.problem_id, "config": to_dict(config)}, indent=1, default=str) + "\n```",
                media_type=rr.MediaType.MARKDOWN), static=True)
            for k in ("perception_s", "seed_s", "optimize_s", "latency_s"):
                self._rr.rec.log(f"{tp.SESSION_LATENCY}/{k}", rr.SeriesLines(names=[k]), static=True)
            self._rr.flush()

    def world(self, t_s: float, obstacles, q_rad) -> None:
        """The true moving obstacles and the robot at t_s."""
        t = self._at(t_s)
        self._write(tp.SESSION_OBSTACLES, "foxglove.SceneUpdate", fx.serialized(fx.obstacles_update, obstacles, t))
        self._write(tp.SESSION_ROBOT, "foxglove.SceneUpdate",
                    fx.serialized(fx.robot_update, "robot", np.asarray(q_rad, float), t, (1.0, 0.55, 0.0, 1.0),
                                  {"q_rad": [float(v) for v in q_rad]}))
        if self._rr is not None:
            self._rr.obstacles(tp.SESSION_OBSTACLES, obstacles, MOVING_RGBA)
            self._rr.robot(tp.SESSION_ROBOT, q_rad)

    def tick(self, tick, perception, motions, times_s, executed_rad, verdict) -> None:
        """One tick: its perception at tick.t_s, its decision, then the executed waypoints and their truth."""
        from fmlog.scene.motions import motions_to_dict

        t = self._at(tick.t_s)
        robot = load_ur5e()
        if perception is not None:
            self._write(tp.camera_topic(0, "depth"), "foxglove.RawImage", fx.serialized(fx.image, perception.depth_m, "camera_0", t))
            self._write(tp.PERCEPTION_POINTS, "foxglove.PointCloud",
                        fx.serialized(fx.point_cloud, perception.points[:, :3], perception.points[:, 3].astype(np.int32),
                                      fx.BASE_FRAME, t))
            if self._rr is not None:
                self._rr.camera(0, perception.depth_m, perception.segmentation, np.asarray(self._K()), self._T())
                self._rr.points(tp.PERCEPTION_POINTS, perception.points[:, :3], perception.points[:, 3].astype(np.int32))
                if len(perception.mesh_triangles):
                    self._rr.mesh(tp.PERCEPTION_MESH, perception.mesh_vertices_m, perception.mesh_triangles)
        arrays = {"q_rad": tick.q_rad, "command_rad": tick.command_rad}
        if tick.seeds_rad is not None:
            arrays["seeds_rad"] = tick.seeds_rad
        if tick.plan_rad is not None:
            arrays["plan_rad"] = tick.plan_rad
        self.arrays(tp.SESSION_TICK, {**tick.summary(), "motions": motions_to_dict(motions)}, **arrays)
        ee_cmd = robot.tool_positions(tick.command_rad)
        self.arrays(tp.SESSION_PLAN, {"tick": tick.index, "event": tick.event}, q_rad=tick.command_rad, ee_path_m=ee_cmd)
        if tick.seeds_rad is not None:
            self.arrays(tp.SESSION_SEEDS, {"tick": tick.index}, ee_path_m=robot.tool_positions(tick.seeds_rad))
        if self._rr is not None:
            if tick.seeds_rad is not None:
                self._rr.strips(tp.SESSION_SEEDS, robot.tool_positions(tick.seeds_rad), SEED_RGBA, 0.002)
            self._rr.strips(tp.SESSION_PLAN, [ee_cmd], PLAN_RGBA, 0.006)
            self._rr.latency({"perception_s": tick.perception_s, "seed_s": tick.seed_s, "optimize_s": tick.optimize_s,
                              "latency_s": tick.latency_s})
        self.event(tick.t_s, tick.event, tick.reason or f"tick {tick.index}")
        for placed in [m for m in motions.moving if getattr(m, "appear_s", None) is not None
                       and times_s[0] <= m.appear_s < times_s[-1]]:
            self.event(placed.appear_s, "drop-in", f"{placed.name} appears above {list(np.round(placed.positions_m[-1], 3))}")
        for t_w, q in zip(times_s, executed_rad):
            self.world(float(t_w), motions.obstacles_at(float(t_w)), q)
            self._trail.append(robot.tool_positions(q))
        if self._rr is not None:
            self._rr.strips(tp.SESSION_EXECUTED, [np.asarray(self._trail)], EXECUTED_RGBA, 0.004)
        if not verdict.collision_free:
            self.event(verdict.first_contact_s, "contact", f"{verdict.link} touches {verdict.obstacle}")
        if self._rr is not None:
            self._rr.flush()

    def _K(self):
        return self._camera["K"]

    def _T(self):
        return self._camera["T_base_cam"]

    def finish(self, result) -> None:
        """The executed motion, the resolved motions and the session's /metrics row."""
        from fmlog.scene.motions import motions_to_dict

        row = result.row
        if row.reached_goal:
            self.event(row.time_to_goal_s, "goal", f"reached at {row.time_to_goal_s:.2f} s"
                       + ("" if not row.collision else f" (after a contact at {row.first_contact_s:.2f} s)"))
        self._at(float(result.times_s[-1]))
        self.arrays(tp.SESSION_RESULT, {"row": row.summary(), "motions": motions_to_dict(result.motions)},
                    times_s=result.times_s, executed_rad=result.executed_rad)
        self.metrics(row.STAGE, row.summary())

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for s in (self._mcap, self._rr):
            if s is not None:
                s.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class NullSessionRecorder:
    """Same API as `SessionRecorder`; records nothing (batches that keep only the `/metrics` row)."""

    paths: list = []

    def start(self, problem, config, camera) -> None: ...
    def tick(self, tick, perception, motions, times_s, executed_rad, verdict) -> None: ...
    def finish(self, result) -> None: ...
    def close(self) -> None: ...

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
