"""`fmlog.Perception`: plan on one's own sensor data instead of the problem's rendered cameras.

Where it sits: it replaces render in the data flow (render -> segment -> reconstruct), so the
planner's cloud and collision field come from the user's points or depth image::

    perception = fmlog.Perception.from_points(xyz_m, labels)            # (N, 3) [m] base frame
    perception = fmlog.Perception.from_depth(depth_m, K, T_base_cam)    # one depth camera
    plan = fmlog.plan(start_rad, goal_rad, perception=perception)

Labels and segmentation images use fmlog's class ids, the same in images and clouds
(`fmlog.record.SEGMENTATION_CLASSES`): 0 background (dropped), 1 robot, 2 obstacle. Without them the
robot is found by the self-filter at the start configuration (what `segment` does for a real camera).
Everything is in the robot base frame (`base_link`, z up, metres); cameras are OpenCV (x right,
y down, z forward) and `T_base_cam` maps camera coordinates into the base frame.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fmlog.errors import PerceptionError

CLASS_BACKGROUND, CLASS_ROBOT, CLASS_OBSTACLE = 0, 1, 2  # fmlog.record.SEGMENTATION_CLASSES


def _array(name: str, value, ndim: int, last: int | None = None, kind: str = "f") -> np.ndarray:
    a = np.asarray(value)
    if a.ndim != ndim or (last is not None and a.shape[-1] != last) or a.size == 0:
        want = f"{ndim}-D" + (f" (..., {last})" if last is not None else "")
        raise PerceptionError(f"Perception: {name} has shape {a.shape}; expected a non-empty {want} array")
    if kind == "f" and a.dtype.kind not in "fiu":
        raise PerceptionError(f"Perception: {name} has dtype {a.dtype}; expected real numbers")
    if kind == "i" and a.dtype.kind not in "iub":
        raise PerceptionError(f"Perception: {name} has dtype {a.dtype}; expected integer class ids "
                              f"({CLASS_BACKGROUND} background, {CLASS_ROBOT} robot, {CLASS_OBSTACLE} obstacle)")
    return a


def _class_ids(name: str, ids: np.ndarray) -> np.ndarray:
    bad = np.setdiff1d(np.unique(ids), [CLASS_BACKGROUND, CLASS_ROBOT, CLASS_OBSTACLE])
    if len(bad):
        raise PerceptionError(f"Perception: {name} holds class ids {bad[:5].tolist()}; allowed {CLASS_BACKGROUND} "
                              f"background, {CLASS_ROBOT} robot, {CLASS_OBSTACLE} obstacle")
    return ids.astype(np.uint8)


@dataclass(frozen=True)
class Perception:
    """One's own view of the scene, for `fmlog.plan(..., perception=...)`. Build it with `from_points`
    or `from_depth`; `perceive` turns it into the planner's cloud and collision field."""

    source: str  # "points" | "depth"
    xyz_m: np.ndarray | None = None  # (N, 3) float64 [m] base frame ("points")
    class_ids: np.ndarray | None = None  # (N,) uint8 or None ("points")
    sensor_origin_m: np.ndarray | None = None  # (3,) [m] ("points": adds the occupancy band behind each point)
    depth_m: np.ndarray | None = None  # (H, W) float32 [m] along the optical axis ("depth")
    K: np.ndarray | None = None  # (3, 3) [px] ("depth")
    T_base_cam: np.ndarray | None = None  # (4, 4) ("depth")
    segmentation: np.ndarray | None = None  # (H, W) uint8 class ids or None ("depth")

    @classmethod
    def from_points(cls, xyz_m, labels=None, *, sensor_origin_m=None) -> Perception:
        """xyz_m (N, 3) [m] in the robot base frame; labels (N,) int class ids (1 robot, 2 obstacle,
        0 background: dropped) or None (the self-filter labels the robot); sensor_origin_m (3,) [m] or
        None: where the sensor was, so that the space just behind each surface point counts as occupied."""
        xyz = _array("xyz_m", xyz_m, 2, 3).astype(np.float64)
        ids = None
        if labels is not None:
            ids = _class_ids("labels", _array("labels", labels, 1, kind="i"))
            if len(ids) != len(xyz):
                raise PerceptionError(f"Perception.from_points: {len(ids)} labels for {len(xyz)} points")
        eye = None if sensor_origin_m is None else _array("sensor_origin_m", sensor_origin_m, 1).astype(np.float64)
        if eye is not None and (eye.shape != (3,) or not np.all(np.isfinite(eye))):
            raise PerceptionError(f"Perception.from_points: sensor_origin_m = {eye.tolist()}; expected 3 finite numbers [m]")
        return cls("points", xyz_m=xyz, class_ids=ids, sensor_origin_m=eye)

    @classmethod
    def from_depth(cls, depth_m, K, T_base_cam, segmentation=None) -> Perception:
        """depth_m (H, W) [m] along the optical axis (inf / NaN / <= 0: no return); K (3, 3) [px];
        T_base_cam (4, 4) (OpenCV camera -> base frame); segmentation (H, W) int class ids (1 robot,
        2 obstacle, 0 background) or None (the self-filter labels the robot)."""
        depth = _array("depth_m", depth_m, 2).astype(np.float32)
        seg = None
        if segmentation is not None:
            seg = _class_ids("segmentation", _array("segmentation", segmentation, 2, kind="i"))
            if seg.shape != depth.shape:
                raise PerceptionError(f"Perception.from_depth: segmentation {seg.shape} != depth_m {depth.shape}")
        Kf = _array("K", K, 2).astype(np.float64)
        T = _array("T_base_cam", T_base_cam, 2).astype(np.float64)
        if Kf.shape != (3, 3) or T.shape != (4, 4):
            raise PerceptionError(f"Perception.from_depth: K {Kf.shape}, T_base_cam {T.shape}; expected (3, 3) and (4, 4)")
        return cls("depth", depth_m=depth, K=Kf, T_base_cam=T, segmentation=seg)

    def summary(self) -> dict[str, float | int | bool | str]:
        if self.source == "points":
            return {"source": "points", "points": int(len(self.xyz_m)), "labelled": self.class_ids is not None,
                    "sensor_origin": self.sensor_origin_m is not None}
        h, w = self.depth_m.shape
        return {"source": "depth", "width": int(w), "height": int(h), "labelled": self.segmentation is not None}

    def perceive(self, problem, config, rec, seeds, goals_rad=None):
        """The planner's perception (`fmlog.plan.plan.Perception`) from this data, recorded like the
        rendered one: the cloud (`segment`), the reconstruction with the robot's volume at start and
        goals freed, its mesh and field. Same signature as `fmlog.plan.plan.perceive`."""
        from fmlog.plan.plan import Perception as Perceived, _robot_configurations
        from fmlog.record import topics as tp

        times = {"render": 0.0}  # nothing rendered: the data is the user's
        robot_q = _robot_configurations(problem, goals_rad)
        with rec.stage("segment"):
            rec.metrics("sensor", self.summary())
            seg, view = self._segment(problem, config, rec, seeds)
            times["segment"] = seg.time_s
            rec.points(tp.PERCEPTION_POINTS_FULL, seg.xyz_m, seg.labels, camera=0)
            rec.points(tp.PERCEPTION_POINTS, seg.points[:, :3], seg.points[:, 3].astype(np.int32))
            rec.metrics("segment", seg.summary())
        with rec.stage("reconstruct"):
            if view is None:
                from fmlog.reconstruct.points import reconstruct_points

                rc = reconstruct_points(seg.obstacle_xyz_m, config.reconstruct, robot_q, eye_m=self.sensor_origin_m)
            else:
                from fmlog.reconstruct import ObservedView, reconstruct

                rc = reconstruct([ObservedView(view[0], view[1], view[2], seg.obstacle_xyz_m, name="camera 0")],
                                 config.reconstruct, robot_q_rad=robot_q)
            times["reconstruct"] = rc.time_s
            if len(rc.mesh_triangles):
                rec.mesh(tp.PERCEPTION_MESH, rc.mesh_vertices_m, rc.mesh_triangles)
            rec.arrays(tp.PERCEPTION_SDF, {"voxel_m": float(rc.sdf.voxel_m)},
                       origin_m=np.asarray(rc.sdf.origin_m, dtype=np.float64), sdf_m=np.asarray(rc.sdf.sdf_m, dtype=np.float32))
            rec.metrics("reconstruct", rc.summary())
        return Perceived(points=seg.points.astype(np.float32), sdf=rc.sdf, times_s=times, mesh=rc.mesh)

    def _segment(self, problem, config, rec, seeds):
        """-> (SegmentResult, (depth_m, K, T_base_cam) or None for points)."""
        q = np.asarray(problem.start_rad, dtype=np.float64)
        rng = seeds.numpy("segment")
        if self.source == "points":
            from fmlog.segment.points import segment_points

            keep = np.ones(len(self.xyz_m), bool) if self.class_ids is None else self.class_ids != CLASS_BACKGROUND
            robot = None if self.class_ids is None else self.class_ids[keep] == CLASS_ROBOT
            return segment_points(self.xyz_m[keep], robot, q, config.segment, rng), None
        from fmlog.segment import segment

        seg_image = self.segmentation if self.segmentation is not None else self_filter_image(
            self.depth_m, self.K, self.T_base_cam, q, config.segment.self_filter_margin_m)
        rec.camera(0, self.depth_m, seg_image, self.K, self.T_base_cam)
        scfg = config.segment if self.segmentation is None else dataclasses.replace(config.segment, label_source="mask")
        result = segment(self.depth_m, self.segmentation, self.K, self.T_base_cam, q, scfg, rng, camera="camera 0")
        return result, (self.depth_m, self.K, self.T_base_cam)


def self_filter_image(depth_m, K, T_base_cam, q_rad, margin_m: float) -> np.ndarray:
    """(H, W) uint8 class ids of a depth image by the self-filter at q_rad (6,) [rad]: 1 where the
    back-projected point lies within margin_m of the robot's capsules, 2 at other returns, 0 without one."""
    from fmlog.segment import backproject, capsule_clearance, posed_capsules

    xyz, flat = backproject(np.asarray(depth_m), np.asarray(K, float), np.asarray(T_base_cam, float))
    image = np.zeros(np.asarray(depth_m).size, dtype=np.uint8)
    p0, p1, r = posed_capsules(np.asarray(q_rad, dtype=np.float64))
    robot = capsule_clearance(xyz, p0, p1, r, margin_m) <= margin_m
    image[flat] = np.where(robot, CLASS_ROBOT, CLASS_OBSTACLE)
    return image.reshape(np.shape(depth_m))
