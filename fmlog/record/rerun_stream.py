"""The Rerun half of a recording: the same topics as entity paths, in a `.rrd` file sink.

Written by `Recorder` alongside MCAP, for looking at a run: a 3-D scene (obstacles, robot capsules,
clouds, mesh, end-effector paths, cameras), a grid of depth images and the cost plots, laid out by
a default blueprint that travels inside the file. Timelines: `stage`, `opt_iter` (run-unique),
`opt_iter_local`, `problem`, and `trajectory_time` [s], along which the robot's links follow the
best plan (`motion`; the blueprint opens on it when a run has one). Seeds and optimized
trajectories are one entity per seed (`/seed/trajectories/<s>`, `/optimize/result/<s>`), coloured
as the seed's cost series, so each can be shown or hidden by its index.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from fmlog.record import topics as tp
from fmlog.record.geometry import robot_capsules
from fmlog.rotations import quat_wxyz_from_matrix, quat_wxyz_from_z_to
from fmlog.robot import load_ur5e

ROBOT_RGBA = (255, 140, 0, 255)
GOAL_RGBA = (80, 220, 120, 110)
OBSTACLE_RGBA = (60, 160, 255, 200)
TABLE_RGBA = (150, 130, 110, 255)
# one colour per cost term (all seeds of a term share it), so the terms plot tells terms apart
TERM_RGB = {"goal": (230, 60, 60), "smoothness": (70, 130, 255), "collision": (255, 160, 30),
            "self_collision": (190, 90, 230), "limits": (240, 230, 60)}
_OTHER_TERM_RGB = ((80, 220, 200), (250, 120, 190), (160, 160, 160))
# entity trees drawn in the 3-D view
IK_GOAL_RGBA = (60, 150, 255, 230)
IK_OTHER_RGBA = (170, 170, 190, 90)
_SCENE_ROOTS = (tp.SCENE, tp.IK, tp.ROBOT, tp.PERCEPTION_POINTS, tp.PERCEPTION_MESH, tp.SEED, tp.OPTIMIZE, tp.CAMERA)
# cleared when the next problem of a file starts (cameras and clouds are logged again for every problem)
_PER_PROBLEM_ROOTS = (tp.SCENE, tp.IK, tp.ROBOT, tp.PERCEPTION_MESH, tp.SEED, tp.OPTIMIZE_RESULT,
                      f"{tp.OPTIMIZE_ITERATE}/paths")
# seed s is drawn (path and cost series) in SEED_RGB[s % len]: a seed's line and its cost curve match
SEED_RGB = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
            (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
BEST_RGB = (255, 255, 255)
_PER_SEED = (tp.SEED_TRAJECTORIES, tp.OPTIMIZE_RESULT)  # `paths` draws these one entity per seed


def seed_rgb(num_seeds: int) -> list[tuple[int, int, int]]:
    return [SEED_RGB[s % len(SEED_RGB)] for s in range(num_seeds)]


def blueprint(num_cameras: int, timeline: str = tp.TIMELINE_OPT_ITER) -> rrb.Blueprint:
    """3-D scene | (row of depth images over the plots), on `timeline` (`problem` for a file of many,
    `trajectory_time` for a run whose robot moves along its plan: then playing, looped, with the
    joint angles beside the cost plots)."""
    cams = [rrb.Spatial2DView(name=f"camera {i} depth", origin=f"{tp.CAMERA}/{i}", contents=["$origin/depth"])
            for i in range(num_cameras)]
    right = [rrb.Grid(*cams, name="depth", grid_columns=min(num_cameras, 3))] if cams else []
    plots = [rrb.TimeSeriesView(name="cost per seed (timeline opt_iter)", origin=f"{tp.OPTIMIZE_ITERATE}/cost",
                                plot_legend=rrb.PlotLegend(corner="RightTop", visible=True)),
             rrb.TimeSeriesView(name="cost terms (timeline opt_iter)", origin=f"{tp.OPTIMIZE_ITERATE}/terms",
                                plot_legend=rrb.PlotLegend(corner="RightTop", visible=False))]
    moving = timeline == tp.TIMELINE_TRAJECTORY
    if moving:  # the cost plots run on opt_iter: a tab behind the joint angles, which run on trajectory_time
        joints = rrb.TimeSeriesView(name="joint angles [rad]", origin=tp.ROBOT_JOINTS,
                                    plot_legend=rrb.PlotLegend(corner="RightTop", visible=True))
        right.append(rrb.Tabs(joints, *plots, active_tab=0))
    else:
        right.append(rrb.Horizontal(*plots))
    hidden = [f"- {tp.camera_topic(i, kind)}" for i in range(num_cameras) for kind in ("depth", "segmentation")]
    panel = (rrb.TimePanel(state="collapsed", timeline=timeline, play_state="playing", loop_mode="all") if moving else
             rrb.TimePanel(state="collapsed" if timeline == tp.TIMELINE_OPT_ITER else "expanded", timeline=timeline))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                name="scene", origin="/",
                contents=[f"{t}/**" for t in _SCENE_ROOTS] + hidden + ([f"- {tp.SCENE_ROBOT}/**"] if moving else []),
                eye_controls=rrb.archetypes.EyeControls3D(position=(1.3, 1.5, 1.3) if moving else (2.2, -1.6, 1.5),
                                                          look_target=(-0.05, -0.25, 0.3) if moving else (0.3, 0.0, 0.2),
                                                          eye_up=(0.0, 0.0, 1.0)),
            ),
            rrb.Vertical(*right, row_shares=[1, 2] if cams else None),
            column_shares=[3, 2],
        ),
        panel,
        collapse_panels=True,
    )


@functools.lru_cache(maxsize=64)
def _link_capsules(label: str) -> dict[str, rr.Capsules3D]:
    """The robot's capsules in their URDF link frames (`geometry.link_local_capsules`), one archetype per
    frame, labelled `label`. Built once per label and process: the geometry never changes, and building
    the seven archetypes took ~2.5 ms of every plan's close."""
    from fmlog.record.geometry import link_local_capsules

    caps: dict[str, list] = {}
    for frame, p0, p1, r, _ in link_local_capsules():
        caps.setdefault(frame, []).append((p0, p1, r))
    return {frame: _capsules3d(np.array([c[0] for c in rows]), np.array([c[1] for c in rows]), [c[2] for c in rows],
                               ROBOT_RGBA, [label] * len(rows), fill_mode="solid") for frame, rows in caps.items()}


def _capsules3d(p0: np.ndarray, p1: np.ndarray, radii, rgba, labels, **kwargs) -> rr.Capsules3D:
    """Capsules from axis ends p0, p1 (C, 3) [m] and radii (C,) [m], one colour, labels hidden in the view."""
    q = quat_wxyz_from_z_to(p1 - p0)
    return rr.Capsules3D(lengths=np.linalg.norm(p1 - p0, axis=-1), radii=radii, translations=p0,
                         quaternions=[rr.Quaternion(xyzw=[*v[1:], v[0]]) for v in q], colors=[rgba] * len(p0),
                         labels=labels, show_labels=False, **kwargs)


def _classes(table: dict) -> rr.AnnotationContext:
    return rr.AnnotationContext([rr.AnnotationInfo(id=k, label=n, color=c) for k, (n, c) in table.items()])


class RerunStream:
    """Logs recorder calls to one `rr.RecordingStream` saved at `path` (via `.part`).

    recording_id: the Rerun recording this file belongs to (default: the run). Shards of one
    generate/eval run share one, so opening their folder in the viewer shows one recording.
    Optimizer iterations are buffered and sent as columns when the stage flushes (one call per
    entity instead of one per iteration and entity): a killed run's .rrd loses at most the cost plot
    of the stage it was in (the MCAP, the system of record, keeps every message).
    expect_motion: the run ends with `motion` (a planning run does): the blueprint opens on
    `trajectory_time` from its first send, so the file's close sends no second one (a blueprint
    costs the close ~8 ms, its own send and its share of Rerun's disconnect; benchmarks/bench_plan.py).
    """

    def __init__(self, path: Path, run: str, metadata: dict, recording_id: str | None = None,
                 flush_stages: bool = False, expect_motion: bool = False):
        self.path = Path(path)
        self.flush_stages = flush_stages  # flush Rerun's batcher at every stage's end (cheap in a writer process)
        self.part = self.path.with_name(f".{self.path.name}.part")
        self.rec = rr.RecordingStream("fmlog", recording_id=recording_id or run)
        self._cameras: set[int] = set()
        self._blueprint_cameras = -1  # camera count of the last blueprint sent (-1: none yet)
        self._times: dict[str, int] = {}  # current value of every timeline
        self._iterates: list[tuple[dict, np.ndarray, dict]] = []  # (times, cost (S,), terms) not sent yet
        self._series: dict[str, int] = {}  # entity -> seed count its SeriesLines names were sent for
        self._problems = 0
        self._metric_keys: dict[str, tuple] = {}  # stage -> numeric keys of its first row
        self._metric_named: set[str] = set()
        self._blueprint_timeline = tp.TIMELINE_OPT_ITER
        self._moving = bool(expect_motion)  # a motion was (or will be) logged: the blueprint opens on trajectory_time
        self.rec.save(self.part)  # the blueprint follows at the first flush, once the cameras are known
        self.rec.send_recording_name(run)
        self.rec.send_property("fmlog", rr.AnyValues(**{k: v if isinstance(v, str) else json.dumps(v)
                                                         for k, v in metadata.items()}))
        self.rec.log(tp.RUN_METADATA, rr.TextDocument("```json\n" + json.dumps(metadata, indent=2) + "\n```",
                                                      media_type=rr.MediaType.MARKDOWN), static=True)
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.set_time(tp.TIMELINE_OPT_ITER, 0)  # so pre-optimization data shows on the opt_iter timeline
        self.rec.set_time(tp.TIMELINE_TRAJECTORY, duration=0.0)  # and on trajectory_time, from its start
        self.rec.log(tp.CAMERA, _classes(tp.SEGMENTATION_CLASSES), static=True)
        self.rec.log(tp.PERCEPTION, _classes(tp.POINT_CLASSES), static=True)

    def set_time(self, timeline: str, value: int) -> None:
        self._times[timeline] = int(value)
        self.rec.set_time(timeline, sequence=int(value))

    def new_problem(self, index: int) -> None:
        """Problem `index` starts: from the second one on, the previous problem's entities are cleared
        (at this point of the timelines), so the `problem` timeline shows one problem at a time."""
        self._send_iterates()
        self.set_time(tp.TIMELINE_PROBLEM, index)
        self._problems += 1
        if self._problems > 1:
            for root in _PER_PROBLEM_ROOTS:
                self.rec.log(root, rr.Clear(recursive=True))

    def scene(self, problem) -> None:
        self.rec.log(tp.SCENE_PROBLEM, rr.TextDocument(problem.problem_id))  # which problem the view shows
        obs = problem.obstacles
        for kind in ("box", "cylinder", "sphere"):
            sel = [o for o in obs if o.kind == kind]
            if not sel:
                continue
            centers = [o.position_m for o in sel]
            quats = [rr.Quaternion(xyzw=[*o.quat_wxyz[1:], o.quat_wxyz[0]]) for o in sel]
            colors = [TABLE_RGBA if o.name == "table" else OBSTACLE_RGBA for o in sel]
            labels = [o.name or f"{kind}{i}" for i, o in enumerate(sel)]
            path = f"{tp.SCENE_OBSTACLES}/{kind}es" if kind == "box" else f"{tp.SCENE_OBSTACLES}/{kind}s"
            if kind == "box":
                arch = rr.Boxes3D(sizes=[o.size_m for o in sel], centers=centers, quaternions=quats,
                                  colors=colors, labels=labels, fill_mode="solid", show_labels=False)
            elif kind == "cylinder":
                arch = rr.Cylinders3D(lengths=[o.size_m[1] for o in sel], radii=[o.size_m[0] for o in sel],
                                      centers=centers, quaternions=quats, colors=colors, labels=labels,
                                      fill_mode="solid", show_labels=False)
            else:
                arch = rr.Ellipsoids3D(radii=[[o.size_m[0]] * 3 for o in sel], centers=centers, colors=colors,
                                       labels=labels, fill_mode="solid", show_labels=False)
            self.rec.log(path, arch)
        self._robot(tp.SCENE_ROBOT, problem.start_rad, ROBOT_RGBA)
        if problem.goal_rad is not None:
            self._robot(tp.SCENE_GOAL, problem.goal_rad, GOAL_RGBA)
            ee = load_ur5e().tool_positions(problem.goal_rad)
            self.rec.log(f"{tp.SCENE_GOAL}/ee", rr.Points3D([ee], radii=0.02, colors=[(40, 200, 80)], labels=["goal"]))
        if problem.goal_pose is not None:
            self._axes(f"{tp.SCENE_GOAL}/pose", problem.goal_pose.T_base_tool(), "goal pose")

    def _axes(self, path: str, T: np.ndarray, label: str) -> None:
        """A pose as three 10 cm arrows (x red, y green, z blue: the approach) from its origin."""
        T = np.asarray(T, dtype=np.float64)
        self.rec.log(path, rr.Arrows3D(origins=[T[:3, 3]] * 3, vectors=(0.1 * T[:3, :3]).T,
                                       colors=[(230, 40, 40), (40, 200, 40), (40, 90, 255)], radii=0.006,
                                       labels=[label, "", ""], show_labels=False))

    def ik_solutions(self, T_base_tool: np.ndarray, q_rad: np.ndarray, goal_index: np.ndarray) -> None:
        self._axes(f"{tp.IK_SOLUTIONS}/target", T_base_tool, "IK target")
        for m, q in enumerate(q_rad):
            goal = m in goal_index
            self._robot(f"{tp.IK_SOLUTIONS}/{'goal' if goal else 'other'}_{m}", q, IK_GOAL_RGBA if goal else IK_OTHER_RGBA)

    def _robot(self, path: str, q_rad, rgba) -> None:
        p0, p1, r, names = robot_capsules(q_rad)
        self.rec.log(path, _capsules3d(p0, p1, r, rgba, names))

    def camera(self, i: int, depth_m, segmentation, K, T_base_cam) -> None:
        base = f"{tp.CAMERA}/{int(i)}"
        T = np.asarray(T_base_cam, dtype=np.float64)
        h, w = depth_m.shape
        self.rec.log(base, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]),
                     rr.Pinhole(image_from_camera=np.asarray(K, dtype=np.float64), resolution=[w, h],
                                camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.15))
        self.rec.log(f"{base}/depth", rr.DepthImage(depth_m, meter=1.0, colormap="turbo"))
        self.rec.log(f"{base}/segmentation", rr.SegmentationImage(segmentation))
        self._cameras.add(int(i))

    def points(self, topic: str, xyz_m, labels) -> None:
        self.rec.log(topic, rr.Points3D(xyz_m, class_ids=np.asarray(labels, dtype=np.uint16), radii=0.004))

    def mesh(self, topic: str, vertices_m, triangles) -> None:
        self.rec.log(topic, rr.Mesh3D(vertex_positions=vertices_m, triangle_indices=triangles,
                                      albedo_factor=(80, 230, 130, 160)))

    def paths(self, topic: str, q_rad, ee_path_m, best_seed: int | None = None) -> None:
        """End-effector paths (S, T, 3); seeds and results one entity per seed, `<topic>/<s>`, in the
        seed's colour (the best result thicker and white)."""
        ee = load_ur5e().tool_positions(q_rad) if ee_path_m is None else np.asarray(ee_path_m)  # (S, T, 3)
        if topic not in _PER_SEED:
            self.rec.log(topic, rr.LineStrips3D(ee, radii=0.003))
            return
        for s, (path, rgb) in enumerate(zip(ee, seed_rgb(len(ee)))):
            best = s == best_seed and topic == tp.OPTIMIZE_RESULT
            self.rec.log(f"{topic}/{s}", rr.LineStrips3D([path], radii=0.006 if best else 0.003,
                                                         colors=[BEST_RGB if best else rgb], labels=[f"seed {s}"],
                                                         show_labels=False))

    def motion(self, q_rad: np.ndarray, dt_s: float, best_seed: int | None) -> None:
        """The robot along q_rad (T, 6) [rad]: each URDF link an entity `/robot/links/<link>` whose
        transform follows the plan on `trajectory_time` (waypoint k at k * dt_s), holding its capsules
        in the link's frame; the joint angles as `/robot/joints` series. Other timelines: the values now."""
        from fmlog.record.geometry import urdf_frame_names, urdf_link_frames
        from fmlog.robot.geometry import JOINT_NAMES

        self._send_iterates()
        q = np.asarray(q_rad, dtype=np.float64)
        T = len(q)
        times = np.arange(T) * float(dt_s)
        indexes = [rr.TimeColumn(tp.TIMELINE_TRAJECTORY, duration=times)]
        indexes += [rr.TimeColumn(t, sequence=[v] * T) for t, v in self._times.items()]
        names, frames = urdf_frame_names(), urdf_link_frames(q)  # (T, 8, 4, 4)
        xyzw = quat_wxyz_from_matrix(frames[..., :3, :3])[..., [1, 2, 3, 0]]  # (T, 8, 4): one vectorized call
        label = "best plan" + ("" if best_seed is None else f" (seed {best_seed})")
        caps = _link_capsules(label)
        for j, frame in enumerate(names):
            entity = f"{tp.ROBOT_LINKS}/{frame}"
            self.rec.send_columns(entity, indexes=indexes,
                                  columns=rr.Transform3D.columns(translation=frames[:, j, :3, 3], quaternion=xyzw[:, j]))
            if frame in caps:
                self.rec.log(entity, caps[frame])
        self.rec.log(tp.ROBOT_JOINTS, rr.SeriesLines(names=list(JOINT_NAMES), colors=list(SEED_RGB[:len(JOINT_NAMES)])), static=True)
        self.rec.send_columns(tp.ROBOT_JOINTS, indexes=indexes,
                              columns=rr.Scalars.columns(scalars=q.reshape(-1)).partition([q.shape[1]] * T))
        self._moving = True

    def iterate(self, cost, terms: dict) -> None:
        """One iteration's cost (S,) and terms {name: (S,)} at the current times; sent at the next flush."""
        self._iterates.append((dict(self._times), np.asarray(cost, dtype=np.float64).ravel(),
                               {k: np.asarray(v, dtype=np.float64).ravel() for k, v in terms.items()}))

    def _send_iterates(self) -> None:
        """The buffered iterations as columns: one send per entity, series named by seed (and term)."""
        rows, self._iterates = self._iterates, []
        while rows:  # runs of rows with the same seed count and terms (one optimization each, usually)
            S, names = len(rows[0][1]), sorted(rows[0][2])
            n = next((i for i, r in enumerate(rows) if len(r[1]) != S or sorted(r[2]) != names), len(rows))
            run, rows = rows[:n], rows[n:]
            timelines = [t for t in run[0][0] if all(t in r[0] for r in run)]
            indexes = [rr.TimeColumn(t, sequence=[r[0][t] for r in run]) for t in timelines]
            entities = {f"{tp.OPTIMIZE_ITERATE}/cost": ([r[1] for r in run], [f"seed {i}" for i in range(S)], seed_rgb(S))}
            for j, k in enumerate(names):
                rgb = TERM_RGB.get(k, _OTHER_TERM_RGB[j % len(_OTHER_TERM_RGB)])
                entities[f"{tp.OPTIMIZE_ITERATE}/terms/{k}"] = ([r[2][k] for r in run], [f"{k} seed {i}" for i in range(S)],
                                                               [rgb] * S)
            for entity, (values, series, colors) in entities.items():
                if self._series.get(entity) != S:
                    self._series[entity] = S
                    self.rec.log(entity, rr.SeriesLines(names=series, colors=colors), static=True)
                self.rec.send_columns(entity, indexes=indexes,
                                      columns=rr.Scalars.columns(scalars=np.concatenate(values)).partition([S] * len(run)))

    def metrics(self, stage: str, summary: dict) -> None:
        """The numeric values of one stage summary as one multi-series entity `/metrics/<stage>` (one
        log call, series named by key). A later row of the stage with other keys goes to
        `/metrics/<stage>/<key>` entities instead (a series entity keeps its dimension)."""
        keys = tuple(k for k, v in summary.items() if isinstance(v, (bool, int, float, np.number)) and not isinstance(v, str))
        if not keys:
            return
        values = np.array([float(summary[k]) for k in keys])
        first = self._metric_keys.setdefault(stage, keys)
        if first == keys:
            if stage not in self._metric_named:
                self._metric_named.add(stage)
                self.rec.log(f"{tp.METRICS}/{stage}", rr.SeriesLines(names=list(keys)), static=True)
            self.rec.log(f"{tp.METRICS}/{stage}", rr.Scalars(values))
            return
        for k, v in zip(keys, values):
            self.rec.log(f"{tp.METRICS}/{stage}/{k}", rr.Scalars(v))

    def log(self, text: str, level: str) -> None:
        self.rec.log(tp.LOG, rr.TextLog(text, level=level.upper()))

    def _send_blueprint(self) -> None:
        """A blueprint with a view per camera seen so far, when that count changed (once per stage at most)."""
        n = max(self._cameras) + 1 if self._cameras else 0
        timeline = (tp.TIMELINE_PROBLEM if self._problems > 1 else
                    tp.TIMELINE_TRAJECTORY if self._moving else tp.TIMELINE_OPT_ITER)
        if n != self._blueprint_cameras or timeline != self._blueprint_timeline:
            self._blueprint_cameras, self._blueprint_timeline = n, timeline
            self.rec.send_blueprint(blueprint(n, timeline))

    def flush(self) -> None:
        """A stage ended: send what this stream buffers (iterations, the blueprint). Rerun's own batcher
        writes to the file within its flush tick (RERUN_FLUSH_TICK_SECS, 0.2 s by default), so a killed
        run loses at most that last batch. An explicit flush per stage (`flush_stages`) costs the planner
        time when it runs in the planner's thread; in the writer process it runs beside the planner and
        leaves less for close to wait on."""
        self._send_iterates()
        self._send_blueprint()
        if self.flush_stages:
            self.rec.flush()

    def close(self, final: bool = True) -> None:
        """Send what is buffered, finish the file, rename it from `.part` (final=False: keep that name)."""
        self._send_iterates()
        self._send_blueprint()
        self.rec.flush()
        self.rec.disconnect()
        if final:
            os.replace(self.part, self.path)
