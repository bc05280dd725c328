"""The Rerun half of a recording: the same topics as entity paths, in a `.rrd` file sink.

Written by `Recorder` alongside MCAP, for looking at a run: a 3-D scene (obstacles, robot capsules,
clouds, mesh, end-effector paths, cameras), a grid of depth images and the cost plots, laid out by
a default blueprint that travels inside the file. Timelines: `stage`, `opt_iter` (run-unique),
`opt_iter_local`, `problem`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from fmlog.record import topics as tp
from fmlog.record.geometry import quat_wxyz_from_z_to, robot_capsules
from fmlog.robot import load_ur5e

ROBOT_RGBA = (255, 140, 0, 255)
GOAL_RGBA = (80, 220, 120, 110)
OBSTACLE_RGBA = (60, 160, 255, 200)
TABLE_RGBA = (150, 130, 110, 255)
# entity trees drawn in the 3-D view
IK_GOAL_RGBA = (60, 150, 255, 230)
IK_OTHER_RGBA = (170, 170, 190, 90)
_SCENE_ROOTS = (tp.SCENE, tp.IK, tp.PERCEPTION_POINTS, tp.PERCEPTION_MESH, tp.SEED, tp.OPTIMIZE, tp.CAMERA)


def blueprint(num_cameras: int) -> rrb.Blueprint:
    """3-D scene | (row of depth images over the cost plots, on the `opt_iter` timeline)."""
    cams = [rrb.Spatial2DView(name=f"camera {i} depth", origin=f"{tp.CAMERA}/{i}", contents=["$origin/depth"])
            for i in range(num_cameras)]
    right = [rrb.Grid(*cams, name="depth", grid_columns=min(num_cameras, 3))] if cams else []
    right.append(rrb.Horizontal(
        rrb.TimeSeriesView(name="cost per seed", origin=f"{tp.OPTIMIZE_ITERATE}/cost",
                           plot_legend=rrb.PlotLegend(visible=False)),
        rrb.TimeSeriesView(name="cost terms", origin=f"{tp.OPTIMIZE_ITERATE}/terms",
                           plot_legend=rrb.PlotLegend(visible=False))))
    hidden = [f"- {tp.camera_topic(i, kind)}" for i in range(num_cameras) for kind in ("depth", "segmentation")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                name="scene", origin="/",
                contents=[f"{t}/**" for t in _SCENE_ROOTS] + hidden,
                eye_controls=rrb.archetypes.EyeControls3D(position=(2.2, -1.6, 1.5), look_target=(0.3, 0.0, 0.2),
                                                          eye_up=(0.0, 0.0, 1.0)),
            ),
            rrb.Vertical(*right, row_shares=[1, 2] if cams else None),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline=tp.TIMELINE_OPT_ITER),
        collapse_panels=True,
    )


def _classes(table: dict) -> rr.AnnotationContext:
    return rr.AnnotationContext([rr.AnnotationInfo(id=k, label=n, color=c) for k, (n, c) in table.items()])


class RerunStream:
    """Logs recorder calls to one `rr.RecordingStream` saved at `path` (via `.part`)."""

    def __init__(self, path: Path, run: str, metadata: dict):
        self.path = Path(path)
        self.part = self.path.with_name(f".{self.path.name}.part")
        self.rec = rr.RecordingStream("fmlog", recording_id=run)
        self._cameras: set[int] = set()
        self._blueprint_cameras = 0  # camera count of the last blueprint sent
        self.rec.save(self.part, default_blueprint=blueprint(0))
        self.rec.send_recording_name(run)
        self.rec.send_property("fmlog", rr.AnyValues(**{k: v if isinstance(v, str) else json.dumps(v)
                                                         for k, v in metadata.items()}))
        self.rec.log(tp.RUN_METADATA, rr.TextDocument("```json\n" + json.dumps(metadata, indent=2) + "\n```",
                                                      media_type=rr.MediaType.MARKDOWN), static=True)
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.set_time(tp.TIMELINE_OPT_ITER, 0)  # so pre-optimization data shows on the opt_iter timeline
        self.rec.log(tp.CAMERA, _classes(tp.SEGMENTATION_CLASSES), static=True)
        self.rec.log(tp.PERCEPTION, _classes(tp.POINT_CLASSES), static=True)

    def set_time(self, timeline: str, value: int) -> None:
        self.rec.set_time(timeline, sequence=int(value))

    def scene(self, problem) -> None:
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
            self.rec.log(path, arch, static=True)
        self._robot(tp.SCENE_ROBOT, problem.start_rad, ROBOT_RGBA)
        if problem.goal_rad is not None:
            self._robot(tp.SCENE_GOAL, problem.goal_rad, GOAL_RGBA)
            ee = load_ur5e().tool_positions(problem.goal_rad)
            self.rec.log(f"{tp.SCENE_GOAL}/ee", rr.Points3D([ee], radii=0.02, colors=[(40, 200, 80)], labels=["goal"]),
                         static=True)
        if problem.goal_pose is not None:
            self._axes(f"{tp.SCENE_GOAL}/pose", problem.goal_pose.T_base_tool(), "goal pose")

    def _axes(self, path: str, T: np.ndarray, label: str) -> None:
        """A pose as three 10 cm arrows (x red, y green, z blue: the approach) from its origin."""
        T = np.asarray(T, dtype=np.float64)
        self.rec.log(path, rr.Arrows3D(origins=[T[:3, 3]] * 3, vectors=(0.1 * T[:3, :3]).T,
                                       colors=[(230, 40, 40), (40, 200, 40), (40, 90, 255)], radii=0.006,
                                       labels=[label, "", ""], show_labels=False), static=True)

    def ik_solutions(self, T_base_tool: np.ndarray, q_rad: np.ndarray, goal_index: np.ndarray) -> None:
        self._axes(f"{tp.IK_SOLUTIONS}/target", T_base_tool, "IK target")
        for m, q in enumerate(q_rad):
            goal = m in goal_index
            self._robot(f"{tp.IK_SOLUTIONS}/{'goal' if goal else 'other'}_{m}", q, IK_GOAL_RGBA if goal else IK_OTHER_RGBA)

    def _robot(self, path: str, q_rad, rgba) -> None:
        p0, p1, r, names = robot_capsules(q_rad)
        q = quat_wxyz_from_z_to(p1 - p0)
        self.rec.log(path, rr.Capsules3D(lengths=np.linalg.norm(p1 - p0, axis=-1), radii=r, translations=p0,
                                         quaternions=[rr.Quaternion(xyzw=[*v[1:], v[0]]) for v in q],
                                         colors=[rgba] * len(r), labels=names, show_labels=False), static=True)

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

    def paths(self, topic: str, q_rad, ee_path_m) -> None:
        ee = load_ur5e().tool_positions(q_rad) if ee_path_m is None else np.asarray(ee_path_m)  # (S, T, 3)
        self.rec.log(topic, rr.LineStrips3D(ee, radii=0.003))

    def iterate(self, cost, terms: dict) -> None:
        self.rec.log(f"{tp.OPTIMIZE_ITERATE}/cost", rr.Scalars(np.asarray(cost, dtype=np.float64)))
        for name, v in terms.items():
            self.rec.log(f"{tp.OPTIMIZE_ITERATE}/terms/{name}", rr.Scalars(np.asarray(v, dtype=np.float64)))

    def metrics(self, stage: str, summary: dict) -> None:
        for k, v in summary.items():
            if isinstance(v, (bool, int, float, np.number)) and not isinstance(v, str):
                self.rec.log(f"{tp.METRICS}/{stage}/{k}", rr.Scalars(float(v)))

    def log(self, text: str, level: str) -> None:
        self.rec.log(tp.LOG, rr.TextLog(text, level=level.upper()))

    def _send_blueprint(self) -> None:
        """A blueprint with a view per camera seen so far, when that count changed (once per stage at most)."""
        n = max(self._cameras) + 1 if self._cameras else 0
        if n != self._blueprint_cameras:
            self._blueprint_cameras = n
            self.rec.send_blueprint(blueprint(n))

    def flush(self) -> None:
        """Start writing what is batched (not waiting for it: the stage ends; `close` waits)."""
        self._send_blueprint()
        self.rec.flush(timeout_sec=0.0)

    def close(self) -> None:
        self._send_blueprint()
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self.part, self.path)
