"""The robot moves in both viewers' files: read back with mcap's own reader and Rerun's.

MCAP: one foxglove.FrameTransforms per waypoint (the URDF's link frames, checked against
pytorch-kinematics FK of the attached URDF), frame-locked link capsules, the URDF attachment, seeds
and results as SceneUpdate line strips, 8UC1 segmentation, class ids in clouds, numeric metrics.
Rerun: the link entities on the trajectory_time timeline, one entity per seed.
"""

import numpy as np
import pytest
import torch

from fmlog.record import Recorder
from fmlog.record import topics as tp
from fmlog.scene.types import rotation_from_quat_wxyz
from record_example import example_problem
from rrd_rows import rrd_rows

T, S, DT = 16, 3, 0.05


@pytest.fixture(scope="module")
def motion_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("motion")
    rng = np.random.default_rng(0)
    problem = example_problem()
    q = np.linspace(problem.start_rad, problem.goal_rad, T)  # (T, 6)
    seeds = q[None] + rng.normal(0, 0.05, (S, T, 6))
    seg = rng.integers(0, 3, (12, 16))
    with Recorder(d, "run") as rec, rec.set_problem(problem.problem_id):
        rec.scene(problem)
        rec.camera(0, rng.random((12, 16), dtype=np.float32), seg, np.eye(3), np.eye(4))
        rec.points(tp.PERCEPTION_POINTS, rng.random((50, 3), dtype=np.float32), np.r_[np.ones(20), np.zeros(30)].astype(int))
        rec.metrics("optimize", {"time_s": 0.25, "num_feasible": 2, "best_feasible": True, "phase": "lbfgs"})
        rec.trajectories(tp.OPTIMIZE_RESULT, seeds.astype(np.float32), init="x", best_seed=2)
        rec.motion(q, DT, seeds_rad=seeds, trajectories_rad=seeds, feasible=np.array([True, False, True]), best_seed=2)
    return d, q, seg


def _messages(path, topic):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        return [(m.log_time, p) for _, _, m, p in make_reader(f, decoder_factories=[DecoderFactory()])
                .iter_decoded_messages(topics=[topic])]


def test_mcap_frames_per_waypoint_match_the_attached_urdf(motion_run):
    import pytorch_kinematics as pk
    from mcap.reader import make_reader

    d, q, _ = motion_run
    with open(d / "run.mcap", "rb") as f:
        (att,) = [a for a in make_reader(f).iter_attachments() if a.name == tp.URDF_ATTACHMENT]
    chain = pk.build_chain_from_urdf(att.data.decode()).to(dtype=torch.float64)
    frames = _messages(d / "run.mcap", tp.ROBOT_FRAMES)
    assert len(frames) == T
    times = np.array([t for t, _ in frames])
    assert np.allclose(np.diff(times), DT * 1e9)  # Foxglove plays them dt apart
    for k, (_, msg) in enumerate(frames):
        fk = chain.forward_kinematics(torch.tensor(q[k]))
        for tf in msg.transforms:
            assert tf.parent_frame_id == "base_link"
            want = fk[tf.child_frame_id].get_matrix()[0].numpy()
            assert np.allclose([tf.translation.x, tf.translation.y, tf.translation.z], want[:3, 3], atol=1e-6)
            r = tf.rotation
            assert np.allclose(rotation_from_quat_wxyz(np.array([r.w, r.x, r.y, r.z])), want[:3, :3], atol=1e-6)
        assert {tf.child_frame_id for tf in msg.transforms} == set(chain.get_frame_names(exclude_fixed=False)) - {"base_link"}
    (_, links), = _messages(d / "run.mcap", tp.ROBOT_LINKS)
    assert all(e.frame_locked and e.frame_id in chain.get_frame_names(exclude_fixed=False) for e in links.entities)
    assert sum(len(e.cylinders) for e in links.entities) == 10  # the ten capsules, in their link frames


def test_mcap_lines_images_clouds_and_metrics_follow_foxglove(motion_run):
    d, _, seg = motion_run
    for topic in (tp.SEED_LINES, tp.OPTIMIZE_LINES):
        (_, up), = _messages(d / "run.mcap", topic)
        assert [len(e.lines[0].points) for e in up.entities] == [T] * S
    (_, res), = _messages(d / "run.mcap", tp.OPTIMIZE_LINES)
    assert [e.lines[0].thickness for e in res.entities] == [2.0, 2.0, 5.0]  # the best seed stands out
    (_, img), = _messages(d / "run.mcap", tp.camera_topic(0, "segmentation"))
    assert img.encoding == "8UC1" and img.step == 16
    assert np.array_equal(np.frombuffer(img.data, np.uint8).reshape(12, 16), seg)
    (_, cloud), = _messages(d / "run.mcap", tp.PERCEPTION_POINTS)
    ids = np.frombuffer(cloud.data, np.dtype([("xyz", "<f4", 3), ("class_id", "<i4")]))["class_id"]
    assert [f.name for f in cloud.fields][-1] == "class_id" and list(np.bincount(ids)) == [0, 20, 30]
    (_, m), = [x for x in _messages(d / "run.mcap", tp.METRICS) if x[1].stage == "optimize"]
    assert {v.key: v.value for v in m.values} == {"time_s": 0.25, "num_feasible": 2.0, "best_feasible": 1.0}


def test_fmlog_readers_return_the_cloud_labels_they_were_given(motion_run):
    from fmlog.record.read import read_arrays

    (b,) = read_arrays(motion_run[0] / "run.mcap", tp.PERCEPTION_POINTS)
    assert list(np.bincount(b.arrays["labels"])) == [30, 20]  # 1 robot, 0 obstacle, as the seed networks read


def test_rrd_links_move_on_trajectory_time(motion_run):
    d = motion_run[0]
    rows = [r for r in rrd_rows(d / "run.rrd", f"{tp.ROBOT_LINKS}/forearm_link") if r.get(tp.TIMELINE_TRAJECTORY) is not None]
    moving = [r for r in rows if r.get("Transform3D:translation") is not None]
    assert len(moving) == T
    for s in range(S):  # one entity per seed, so each can be shown or hidden by its index
        (strip,) = [r for r in rrd_rows(d / "run.rrd", f"{tp.OPTIMIZE_RESULT}/{s}") if r.get("LineStrips3D:strips")]
        assert len(strip["LineStrips3D:strips"][0]) == T
    assert rrd_rows(d / "run.rrd", tp.ROBOT_JOINTS)


def _blueprint_timelines(rrd) -> list[list[str]]:
    """Per blueprint the .rrd holds (in the reader's order, which is not the file's), the timelines its time
    panel opens on."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    out = []
    for store in reader.blueprints():
        names = []
        for c in reader.stream(store=store):
            batch = c.to_record_batch()
            if str(c.entity_path) == "/time_panel" and "TimePanelBlueprint:timeline" in batch.schema.names:
                names += [v for row in batch.column("TimePanelBlueprint:timeline").to_pylist() for v in row]
        out.append(names)
    return out


@pytest.mark.parametrize("expect_motion", [False, True])
def test_a_run_that_ends_with_a_motion_sends_one_blueprint_on_its_timeline(tmp_path, expect_motion):
    """expect_motion (what a planning run passes) sends the motion's blueprint from the first flush on, so the
    close sends no second one; without it the file holds the first flush's (opt_iter) and the close's (the motion's)."""
    rng = np.random.default_rng(0)
    problem = example_problem()
    q = np.linspace(problem.start_rad, problem.goal_rad, T)
    with Recorder(tmp_path, "run", expect_motion=expect_motion) as rec, rec.set_problem(problem.problem_id):
        with rec.stage("render"):
            rec.camera(0, rng.random((12, 16), dtype=np.float32), rng.integers(0, 3, (12, 16)), np.eye(3), np.eye(4))
        rec.motion(q, DT)
    timelines = sorted(_blueprint_timelines(tmp_path / "run.rrd"))
    want = [[tp.TIMELINE_TRAJECTORY]] if expect_motion else sorted([[tp.TIMELINE_OPT_ITER], [tp.TIMELINE_TRAJECTORY]])
    assert timelines == want, timelines
