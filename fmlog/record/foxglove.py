"""Foxglove well-known protobuf messages: encode recorder inputs, decode back to numpy.

The MCAP side of `fmlog.record` for point clouds, depth/segmentation images, camera calibration and
pose, scene primitives, meshes and log lines. Decoders return `dict[str, np.ndarray]` + attrs so
`fmlog.record.read` can treat every topic as an array bundle.
"""

from __future__ import annotations

import json

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from fmlog.rotations import quat_wxyz_from_matrix, quat_wxyz_from_z_to, rotation_from_quat_wxyz

BASE_FRAME = "base_link"
CLASSES = {c.DESCRIPTOR.full_name: c for c in
           (CameraCalibration, FrameTransform, FrameTransforms, Log, PointCloud, RawImage, SceneUpdate)}
# A cloud's `class_id` field holds the class ids of the segmentation images (topics.SEGMENTATION_CLASSES:
# 1 robot, 2 obstacle), one label convention for images and clouds; files written before it hold a
# `label` field in the seed networks' convention (1 robot, 0 obstacle), which readers return as is.
_POINT_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("class_id", "<i4")])
_LEGACY_POINT_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("label", "<i4")])
CLASS_OBSTACLE = 2  # topics.SEGMENTATION_CLASSES
# 8UC1: what Foxglove's Image panel shows for class ids (0/1/2); 32SC1 is read from older files
_IMAGE_ENCODINGS = {"32FC1": np.dtype("<f4"), "8UC1": np.dtype("u1"), "32SC1": np.dtype("<i4")}
_F = PackedElementField


def _stamp(msg, t_ns: int) -> None:
    msg.timestamp.FromNanoseconds(int(t_ns))


def class_ids_from_labels(labels: np.ndarray) -> np.ndarray:
    """Cloud labels (1 robot, 0 obstacle: `fmlog.seed.SeedCondition`) -> class ids (1 robot, 2 obstacle)."""
    labels = np.asarray(labels)
    return np.where(labels == 1, 1, CLASS_OBSTACLE).astype(np.int32)


def labels_from_class_ids(class_ids: np.ndarray) -> np.ndarray:
    """Class ids (1 robot, 2 obstacle) -> cloud labels (1 robot, 0 obstacle); inverse of `class_ids_from_labels`."""
    return (np.asarray(class_ids) == 1).astype(np.int32)


def point_cloud(xyz_m: np.ndarray, labels: np.ndarray, frame_id: str, t_ns: int) -> PointCloud:
    """xyz_m (N, 3) float32 [m], labels (N,) int (1 robot, 0 obstacle) -> PointCloud with fields x, y, z
    and class_id (int32, the segmentation images' ids: 1 robot, 2 obstacle; Foxglove colours by it)."""
    packed = np.empty(len(xyz_m), _POINT_DTYPE)
    packed["x"], packed["y"], packed["z"] = xyz_m[:, 0], xyz_m[:, 1], xyz_m[:, 2]
    packed["class_id"] = class_ids_from_labels(labels)
    msg = PointCloud(frame_id=frame_id, point_stride=16, data=packed.tobytes())
    msg.pose.orientation.w = 1.0
    for i, name in enumerate(("x", "y", "z")):
        msg.fields.add(name=name, offset=4 * i, type=_F.FLOAT32)
    msg.fields.add(name="class_id", offset=12, type=_F.INT32)
    _stamp(msg, t_ns)
    return msg


def image(img: np.ndarray, frame_id: str, t_ns: int) -> RawImage:
    """(H, W) float32 depth [m] -> 32FC1; (H, W) integer class ids (0..255) -> 8UC1."""
    enc = "32FC1" if img.dtype.kind == "f" else "8UC1"
    if enc == "8UC1" and img.size and (img.min() < 0 or img.max() > 255):
        raise ValueError(f"class ids must lie in 0..255 for 8UC1, got {img.min()}..{img.max()}")
    arr = np.ascontiguousarray(img, dtype=_IMAGE_ENCODINGS[enc])
    msg = RawImage(frame_id=frame_id, width=arr.shape[1], height=arr.shape[0], encoding=enc,
                   step=arr.dtype.itemsize * arr.shape[1], data=arr.tobytes())
    _stamp(msg, t_ns)
    return msg


def calibration(K: np.ndarray, width: int, height: int, frame_id: str, t_ns: int) -> CameraCalibration:
    K = np.asarray(K, dtype=np.float64)
    P = np.zeros((3, 4))
    P[:, :3] = K
    msg = CameraCalibration(frame_id=frame_id, width=width, height=height, distortion_model="plumb_bob",
                            D=[0.0] * 5, K=K.ravel().tolist(), R=np.eye(3).ravel().tolist(), P=P.ravel().tolist())
    _stamp(msg, t_ns)
    return msg


def frame_transform(T_parent_child: np.ndarray, parent: str, child: str, t_ns: int) -> FrameTransform:
    """One frame (4, 4) under its parent at t_ns (a camera's pose)."""
    return frame_transforms_series(np.asarray(T_parent_child)[None, None], parent, [child], [t_ns])[0].transforms[0]


def frame_transforms(T_parent_child: np.ndarray, parent: str, children, t_ns: int) -> FrameTransforms:
    """Frames (F, 4, 4) under one parent, one FrameTransform each (a TF tree's state at t_ns)."""
    return frame_transforms_series(np.asarray(T_parent_child)[None], parent, children, [t_ns])[0]


def frame_transforms_series(T_parent_child: np.ndarray, parent: str, children, t_ns) -> list[FrameTransforms]:
    """A TF tree's states over time: frames (K, F, 4, 4) under one parent at log times t_ns (K,) ->
    K FrameTransforms. The quaternions are converted in one vectorized call: for a plan's 128 x 7 frames the
    series took 5.5 ms against 46 ms one matrix and one message at a time (measured side by side, 2026-12-22)."""
    T = np.asarray(T_parent_child, dtype=np.float64)
    wxyz = quat_wxyz_from_matrix(T[..., :3, :3])
    translations, rotations = T[..., :3, 3].tolist(), wxyz[..., [1, 2, 3, 0]].tolist()  # xyzw, as the schema orders
    out = []
    for t, ps, qs in zip(t_ns, translations, rotations):
        stamp = {"seconds": int(t) // 1_000_000_000, "nanos": int(t) % 1_000_000_000}
        out.append(FrameTransforms(transforms=[
            FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                           translation=dict(zip("xyz", p)), rotation=dict(zip("xyzw", r)))
            for child, p, r in zip(children, ps, qs)]))
    return out


def robot_frames_series(q_rad: np.ndarray, parent: str, t_ns) -> list[FrameTransforms]:
    """The robot's URDF link frames along q_rad (K, 6) [rad] under `parent` (the base) at log times t_ns
    (K,): `frame_transforms_series` of `geometry.urdf_link_frames`. The kinematics runs here, in the
    encoder, so a writer process does it, not the planner."""
    from fmlog.record.geometry import urdf_frame_names, urdf_link_frames

    return frame_transforms_series(urdf_link_frames(q_rad)[:, 1:], parent, urdf_frame_names()[1:], t_ns)


def serialized_series(build, *args) -> list[bytes]:
    """[m.SerializeToString() for m in build(*args)]: the encoder of a message series written at once
    (`McapSink.encode_write_series`)."""
    return [m.SerializeToString() for m in build(*args)]


def robot_links_update(entity_prefix: str, t_ns: int, rgba, metadata: dict) -> SceneUpdate:
    """The robot's capsules as one frame-locked entity per URDF link frame (`geometry.link_local_capsules`):
    the entities move with the link frames, so a viewer playing the frames' transforms plays the motion."""
    from fmlog.record.geometry import link_local_capsules

    up = SceneUpdate()
    by_frame: dict[str, list] = {}
    for frame, p0, p1, r, name in link_local_capsules():
        by_frame.setdefault(frame, []).append((p0, p1, r))
    for frame, caps in by_frame.items():
        e = up.entities.add(id=f"{entity_prefix}/{frame}", frame_id=frame, frame_locked=True)
        _stamp(e, t_ns)
        for k, v in {**metadata, "link": frame}.items():
            e.metadata.add(key=k, value=v if isinstance(v, str) else json.dumps(v))
        for p0, p1, r in caps:
            _capsule(e, np.asarray(p0), np.asarray(p1), r, rgba)
    return up


def tool_lines_update(entity_prefix: str, q_rad: np.ndarray, t_ns: int, rgba, metadata: list[dict],
                      thickness_px: np.ndarray | None = None) -> SceneUpdate:
    """`lines_update` of the tool paths of trajectories q_rad (S, T, 6) [rad] (forward kinematics here,
    in the encoder: a writer process runs it, not the planner)."""
    from fmlog.robot import load_ur5e

    return lines_update(entity_prefix, load_ur5e().tool_positions(q_rad), t_ns, rgba, metadata, thickness_px)


def lines_update(entity_prefix: str, paths_m: np.ndarray, t_ns: int, rgba, metadata: list[dict],
                 thickness_px: np.ndarray | None = None) -> SceneUpdate:
    """Paths (S, T, 3) [m] as one entity `<prefix>/<s>` each, holding a LINE_STRIP primitive (pixels
    thick, base frame); metadata[s] goes on entity s (seed index, feasibility, cost)."""
    up = SceneUpdate()
    paths_m = np.asarray(paths_m, dtype=np.float64)
    for s, path in enumerate(paths_m):
        e = _entity(up, f"{entity_prefix}/{s}", t_ns, metadata[s] if metadata else {})
        line = e.lines.add(type=LinePrimitive.Type.LINE_STRIP, scale_invariant=True,
                           thickness=float(2.0 if thickness_px is None else thickness_px[s]))
        _pose(line, (0, 0, 0), (1, 0, 0, 0))
        _rgba(line, rgba[s] if np.ndim(rgba) == 2 else rgba)
        line.MergeFromString(_packed_points(line, path))
    return up


def log(text: str, level: str, name: str, t_ns: int) -> Log:
    lvl = Log.Level.Value(level.upper()) if level.upper() in Log.Level.keys() else Log.Level.INFO
    msg = Log(level=lvl, message=text, name=name)
    _stamp(msg, t_ns)
    return msg


def _entity(update: SceneUpdate, entity_id: str, t_ns: int, metadata: dict):
    e = update.entities.add(id=entity_id, frame_id=BASE_FRAME)
    _stamp(e, t_ns)
    for k, v in metadata.items():
        e.metadata.add(key=k, value=v if isinstance(v, str) else json.dumps(v))
    return e


def _pose(prim, position, quat_wxyz) -> None:
    prim.pose.position.x, prim.pose.position.y, prim.pose.position.z = map(float, position)
    w, x, y, z = map(float, quat_wxyz)
    prim.pose.orientation.x, prim.pose.orientation.y, prim.pose.orientation.z, prim.pose.orientation.w = x, y, z, w


def _rgba(prim, rgba) -> None:
    prim.color.r, prim.color.g, prim.color.b, prim.color.a = rgba


def obstacles_update(obstacles, t_ns: int) -> SceneUpdate:
    """One entity per obstacle (cube / cylinder / sphere primitive); metadata keeps kind/size/name."""
    up = SceneUpdate()
    for i, ob in enumerate(obstacles):
        e = _entity(up, ob.name or f"obstacle{i}", t_ns, {"kind": ob.kind, "size_m": list(ob.size_m),
                                                         "position_m": list(ob.position_m),
                                                         "quat_wxyz": list(ob.quat_wxyz), "name": ob.name})
        if ob.kind == "box":
            p = e.cubes.add()
            p.size.x, p.size.y, p.size.z = ob.size_m
        elif ob.kind == "cylinder":
            p = e.cylinders.add(bottom_scale=1.0, top_scale=1.0)
            p.size.x = p.size.y = 2 * ob.size_m[0]
            p.size.z = ob.size_m[1]
        else:
            p = e.spheres.add()
            p.size.x = p.size.y = p.size.z = 2 * ob.size_m[0]
        _pose(p, ob.position_m, ob.quat_wxyz)
        _rgba(p, (0.35, 0.6, 1.0, 0.8) if ob.name != "table" else (0.5, 0.45, 0.4, 1.0))
    return up


def capsules_update(entity_id: str, p0, p1, radii, t_ns: int, rgba, metadata: dict) -> SceneUpdate:
    """Capsules drawn as a cylinder + two end spheres each."""
    up = SceneUpdate()
    e = _entity(up, entity_id, t_ns, metadata)
    for a, b, r in zip(p0, p1, radii):
        _capsule(e, a, b, r, rgba)
    return up


def _capsule(e, a: np.ndarray, b: np.ndarray, r: float, rgba) -> None:
    """One capsule a -> b of radius r [m] on entity e: a cylinder and two end spheres."""
    (q,) = quat_wxyz_from_z_to((b - a)[None])
    c = e.cylinders.add(bottom_scale=1.0, top_scale=1.0)
    c.size.x = c.size.y = 2 * r
    c.size.z = float(np.linalg.norm(b - a))
    _pose(c, (a + b) / 2, q)
    _rgba(c, rgba)
    for end in (a, b):
        s = e.spheres.add()
        s.size.x = s.size.y = s.size.z = 2 * r
        _pose(s, end, (1, 0, 0, 0))
        _rgba(s, rgba)


def robot_update(entity_id: str, q_rad, t_ns: int, rgba, metadata: dict) -> SceneUpdate:
    """The UR5e at q_rad (6,) [rad] as posed capsules (`capsules_update`)."""
    from fmlog.record.geometry import robot_capsules

    p0, p1, r, _ = robot_capsules(q_rad)
    return capsules_update(entity_id, p0, p1, r, t_ns, rgba, metadata)


def serialized(build, *args) -> bytes:
    """build(*args).SerializeToString(): the encoder `Recorder` hands the MCAP stream, so a message is
    built where the stream runs (in this process or in the writer process)."""
    return build(*args).SerializeToString()


def mesh_update(entity_id: str, vertices_m: np.ndarray, triangles: np.ndarray, t_ns: int) -> SceneUpdate:
    up = SceneUpdate()
    e = _entity(up, entity_id, t_ns, {"vertices_dtype": np.asarray(vertices_m).dtype.str,
                                          "triangles_dtype": np.asarray(triangles).dtype.str})
    tri = e.triangles.add()
    _pose(tri, (0, 0, 0), (1, 0, 0, 0))
    _rgba(tri, (0.3, 0.9, 0.5, 0.7))
    tri.MergeFromString(_packed_points(tri, np.asarray(vertices_m, dtype=np.float64)))
    tri.indices.extend(np.asarray(triangles).ravel().tolist())
    return up


# One length-delimited Point3 on the wire: field tag, length, then x, y, z as tagged doubles.
_POINT3_RECORD = np.dtype([("tag", "u1"), ("len", "u1"), ("tx", "u1"), ("x", "<f8"), ("ty", "u1"), ("y", "<f8"),
                           ("tz", "u1"), ("z", "<f8")])


def _packed_points(prim, xyz: np.ndarray) -> bytes:
    """The wire bytes of `prim.points` for xyz (V, 3): one fixed-size Point3 record per vertex.

    Building thousands of Point3 messages one by one in Python costs ~10 ms per mesh; the encoding
    is fixed-size (three tagged doubles), so numpy writes it and protobuf parses it in C.
    """
    field = prim.DESCRIPTOR.fields_by_name["points"].number
    out = np.empty(len(xyz), _POINT3_RECORD)
    out["tag"], out["len"] = (field << 3) | 2, _POINT3_RECORD.itemsize - 2
    out["tx"], out["ty"], out["tz"] = (1 << 3) | 1, (2 << 3) | 1, (3 << 3) | 1  # Point3 x=1, y=2, z=3 (fixed64)
    out["x"], out["y"], out["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    return out.tobytes()


# ---- decoders: message -> (arrays, attrs) ----------------------------------------------------
def decode(schema_name: str, data: bytes) -> tuple[dict[str, np.ndarray], dict]:
    """One payload parsed by this checkout's class of `schema_name` -> (arrays, attrs)."""
    return fields(schema_name, CLASSES[schema_name].FromString(data))


def fields(schema_name: str, msg) -> tuple[dict[str, np.ndarray], dict]:
    """A parsed foxglove message (by whichever generated class) -> (arrays, attrs)."""
    return _DECODERS[schema_name](msg)


def _dec_points(msg: PointCloud):
    """-> xyz_m (N, 3) and labels (N,) in the seed networks' convention (1 robot, 0 obstacle), plus
    class_ids (N,) (1 robot, 2 obstacle) for a file that stores them."""
    fields = {f.name for f in msg.fields}
    packed = np.frombuffer(msg.data, _POINT_DTYPE if "class_id" in fields else _LEGACY_POINT_DTYPE)
    xyz = np.stack([packed["x"], packed["y"], packed["z"]], axis=-1)
    if "class_id" in fields:
        ids = packed["class_id"].copy()
        return {"xyz_m": xyz, "labels": labels_from_class_ids(ids), "class_ids": ids}, {"frame_id": msg.frame_id}
    return {"xyz_m": xyz, "labels": packed["label"].copy()}, {"frame_id": msg.frame_id}


def _dec_image(msg: RawImage):
    arr = np.frombuffer(msg.data, _IMAGE_ENCODINGS[msg.encoding]).reshape(msg.height, msg.width)
    return {"image": arr}, {"frame_id": msg.frame_id, "encoding": msg.encoding}


def _dec_calibration(msg: CameraCalibration):
    return ({"K": np.array(msg.K).reshape(3, 3)},
            {"frame_id": msg.frame_id, "width": msg.width, "height": msg.height})


def _dec_transform(msg: FrameTransform):
    T = np.eye(4)
    r = msg.rotation
    T[:3, :3] = rotation_from_quat_wxyz(np.array([r.w, r.x, r.y, r.z]))
    T[:3, 3] = msg.translation.x, msg.translation.y, msg.translation.z
    return {"T": T}, {"parent": msg.parent_frame_id, "child": msg.child_frame_id}


def _dec_transforms(msg: FrameTransforms):
    decoded = [_dec_transform(t) for t in msg.transforms]
    T = np.stack([d[0]["T"] for d in decoded]) if decoded else np.zeros((0, 4, 4))
    return {"T": T}, {"parent": [d[1]["parent"] for d in decoded], "child": [d[1]["child"] for d in decoded]}


def _dec_log(msg: Log):
    return {}, {"text": msg.message, "level": Log.Level.Name(msg.level), "name": msg.name}


def _dec_scene(msg: SceneUpdate):
    arrays, entities = {}, []
    for e in msg.entities:
        meta = {kv.key: kv.value for kv in e.metadata}
        entities.append({"id": e.id, **meta})
        for tri in e.triangles:
            arrays["vertices_m"] = np.array([[p.x, p.y, p.z] for p in tri.points],
                                            dtype=meta.get("vertices_dtype", "<f8")).reshape(-1, 3)
            arrays["triangles"] = np.array(tri.indices, dtype=meta.get("triangles_dtype", "<i8")).reshape(-1, 3)
    return arrays, {"entities": entities}


_DECODERS = {"foxglove.PointCloud": _dec_points, "foxglove.RawImage": _dec_image,
             "foxglove.CameraCalibration": _dec_calibration, "foxglove.FrameTransform": _dec_transform,
             "foxglove.FrameTransforms": _dec_transforms,
             "foxglove.Log": _dec_log, "foxglove.SceneUpdate": _dec_scene}
