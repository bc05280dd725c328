"""Record -> read back: every message kind, bit-identical arrays, identical attrs, Polars schema."""

import warnings

import numpy as np
import polars as pl
import pytest

from fmlog.errors import RecordingError
from fmlog.record import NullRecorder, Recorder, TOPICS
from record_example import example_problem
from fmlog.record.read import read_arrays, read_metadata, read_metrics, read_table


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    rng = np.random.default_rng(7)
    d = tmp_path_factory.mktemp("rt")
    data = {
        "depth": rng.random((12, 16), dtype=np.float32),
        "seg": rng.integers(0, 3, (12, 16)).astype(np.int32),
        "K": np.array([[20.0, 0, 8], [0, 20.0, 6], [0, 0, 1]]),
        "xyz": rng.random((1024, 3), dtype=np.float32),
        "labels": rng.integers(0, 2, 1024),
        "verts": rng.random((9, 3)).astype(np.float32),
        "tris": rng.integers(0, 9, (4, 3)),
        "q": rng.random((3, 128, 6), dtype=np.float32),
        "ee": rng.random((3, 128, 3), dtype=np.float32),
        "sdf": rng.standard_normal((4, 5, 6)).astype(np.float32),
    }
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [1.0, 0.5, 0.8]
    data["T"] = T
    with Recorder(d, metadata={"config": {"lr": 0.1}, "seeds": {"scene": 3}}, rerun=False) as rec:
        with rec.stage("scene"):
            rec.scene(example_problem())
        with rec.stage("render"):
            rec.camera(0, data["depth"], data["seg"], data["K"], T)
            rec.points("/perception/points", data["xyz"], data["labels"])
            rec.mesh("/perception/mesh", data["verts"], data["tris"])
        with rec.set_problem("env1-seed9"):
            rec.trajectories("/seed/trajectories", data["q"], data["ee"], initializer="fm-1", steps=2)
            for opt in range(2):
                for it in range(3):
                    rec.iterate(it, np.full(3, it, np.float64), {"smooth": np.arange(3.0)}, data["q"] if it == 2 else None)
        rec.arrays("/perception/sdf", {"voxel_m": 0.02}, sdf_m=data["sdf"], origin_m=np.zeros(3))
        rec.metrics("check", {"success": True, "n": 3, "cost": 0.5, "method": "fm-1"})
        rec.log("hello", level="WARNING")
    return d, data


def _one(d, topic, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an intact file must not warn
        (b,) = read_arrays(d, topic, **kw)
    return b


def test_every_message_kind_round_trips(recorded):
    d, data = recorded
    b = _one(d, "/camera/0/depth")
    assert b.arrays["image"].dtype == np.float32 and np.array_equal(b.arrays["image"], data["depth"])
    assert np.array_equal(_one(d, "/camera/0/segmentation").arrays["image"], data["seg"])
    assert np.array_equal(_one(d, "/camera/0/calibration").arrays["K"], data["K"])
    np.testing.assert_allclose(_one(d, "/camera/0/pose").arrays["T"], data["T"], atol=1e-12)
    pts = _one(d, "/perception/points").arrays
    assert np.array_equal(pts["xyz_m"], data["xyz"]) and np.array_equal(pts["labels"], data["labels"])
    mesh = _one(d, "/perception/mesh").arrays
    assert np.array_equal(mesh["vertices_m"], data["verts"]) and mesh["vertices_m"].dtype == np.float32
    assert np.array_equal(mesh["triangles"], data["tris"])
    seeds = _one(d, "/seed/trajectories")
    assert np.array_equal(seeds.arrays["q_rad"], data["q"]) and np.array_equal(seeds.arrays["ee_path_m"], data["ee"])
    assert seeds.attrs == {"initializer": "fm-1", "steps": 2} and seeds.problem_id == "env1-seed9"
    sdf = _one(d, "/perception/sdf")
    assert np.array_equal(sdf.arrays["sdf_m"], data["sdf"]) and sdf.attrs == {"voxel_m": 0.02}
    assert sdf.problem_id == ""  # the set_problem context ended
    prob = _one(d, "/scene/problem")
    assert np.array_equal(prob.arrays["goal_rad"], example_problem().goal_rad)
    assert [o["name"] for o in prob.attrs["obstacles"]] == [o.name for o in example_problem().obstacles]
    obs = _one(d, "/scene/obstacles").attrs["entities"]
    assert [e["id"] for e in obs] == ["table", "box_a", "box_b", "shelf"]
    assert _one(d, "/log").attrs == {"text": "hello", "level": "WARNING", "name": seeds.run}
    for topic in ("/scene/robot", "/scene/goal"):
        assert _one(d, topic).attrs["entities"]


def test_iterations_carry_a_run_unique_counter(recorded):
    d, data = recorded
    its = read_arrays(d, "/optimize/iterate", problem_id="env1-seed9")
    assert [b.attrs["opt_iter"] for b in its] == [1, 2, 3, 4, 5, 6]
    assert [b.attrs["iteration"] for b in its] == [0, 1, 2, 0, 1, 2]
    assert [b.attrs["optimization"] for b in its] == [0, 0, 0, 1, 1, 1]
    assert np.array_equal(its[2].arrays["q_rad"], data["q"]) and "q_rad" not in its[0].arrays
    assert read_arrays(d, "/optimize/iterate", problem_id="other") == []


def test_metadata_record(recorded):
    d, _ = recorded
    meta = read_metadata(next(d.glob("*.mcap")))
    assert meta["config"] == {"lr": 0.1} and meta["seeds"] == {"scene": 3}
    assert meta["fmlog_version"] == "0.1.0" and meta["git_revision"]


def test_metrics_table_schema(recorded):
    d, _ = recorded
    df = read_metrics(d)
    assert df.schema["run"] == pl.String and df.schema["stage"] == pl.String
    assert df.schema["problem_id"] == pl.String and df.schema["log_time_ns"] == pl.Int64
    assert df.schema["wall_time_s"] == pl.Float64 and df.schema["success"] == pl.Boolean
    assert df.schema["n"] == pl.Int64 and df.schema["method"] == pl.String
    assert df["stage"].to_list() == ["scene", "render", "check"]
    assert df.filter(pl.col("stage") == "scene")["success"].to_list() == [None]


def test_table_uses_fixed_arrays_when_shapes_agree(recorded):
    d, data = recorded
    df = read_table(d, "/optimize/iterate")
    assert df.schema["cost"] == pl.Array(pl.Float64, 3)
    assert df.schema["q_rad"] == pl.List(pl.Float32)  # only some rows carry q
    assert df["q_rad__shape"].to_list()[2] == [3, 128, 6]
    np.testing.assert_array_equal(df["q_rad"][2].to_numpy().reshape(3, 128, 6), data["q"])
    assert read_table(d, "/seed/trajectories").schema["q_rad"] == pl.Array(pl.Float32, (3, 128, 6))


def test_bad_input_names_the_problem(tmp_path):
    with Recorder(tmp_path, rerun=False) as rec:
        with pytest.raises(RecordingError, match="xyz_m"):
            rec.points("/perception/points", np.zeros((4, 2)), np.zeros(4))
        with pytest.raises(RecordingError, match="flat scalars"):
            rec.metrics("x", {"a": [1, 2]})
    with pytest.raises(RecordingError, match="exists"):
        Recorder(tmp_path, rerun=False)


def test_null_recorder_accepts_the_same_calls():
    rec = NullRecorder("/nonexistent", name="x", metadata={}, mcap=True, rerun=True)
    with rec, rec.stage("s"), rec.set_problem("p"):
        rec.scene(example_problem())
        rec.camera(0, np.zeros((2, 2), np.float32), np.zeros((2, 2), np.int32), np.eye(3), np.eye(4))
        rec.points("/perception/points", np.zeros((3, 3), np.float32), np.zeros(3, int), camera=1)
        rec.mesh("/perception/mesh", np.zeros((3, 3)), np.zeros((1, 3), int))
        rec.trajectories("/seed/trajectories", np.zeros((1, 4, 6), np.float32), None, name="x")
        rec.iterate(0, np.zeros(1), {"a": np.zeros(1)}, None, None)
        rec.arrays("/check/verdict", {"a": 1}, ok=np.ones(1))
        rec.metrics("s", {"a": 1})
        rec.log("x")
    rec.close()
    public = {n for n in dir(Recorder) if not n.startswith("_") and callable(getattr(Recorder, n))}
    assert public <= {n for n in dir(NullRecorder) if callable(getattr(NullRecorder, n))}


def test_topics_table_covers_the_writer():
    for topic, (schema, archetype, desc) in TOPICS.items():
        assert topic.startswith("/") and schema and archetype and desc


def test_a_stage_is_timed_once(tmp_path):
    with Recorder(tmp_path, rerun=False) as rec:
        with rec.stage("render"):
            rec.metrics("render", {"time_s": 0.25})  # the stage's own summary
        with rec.stage("check"):
            for b in (0, 5):
                rec.metrics("check", {"budget": b})
        with rec.stage("quiet"):
            pass
        rec.metrics("plan", {"success": True})
    df = read_metrics(tmp_path)
    assert df["stage"].to_list() == ["render", "check", "check", "quiet", "plan"]  # no extra timing rows
    timed = df.filter(pl.col("stage") != "plan")
    assert timed["wall_time_s"].is_not_null().all() and timed["stage_index"].to_list() == [1, 2, 2, 3]
    assert df.filter(pl.col("stage") == "plan")["wall_time_s"].to_list() == [None]


def test_old_key_names_are_migrated_on_read(tmp_path):
    with Recorder(tmp_path, rerun=False) as rec:
        rec.metrics("render", {"render_time_s": 0.1, "render_cameras": 6})
        rec.metrics("seed", {"initializer": "fm-2", "seed_spread_rad": 0.3, "time_s": 0.01})
        rec.metrics("check", {"init": "fm-2", "render_time_s": 1.0})  # only the listed stages are renamed
    df = read_metrics(tmp_path)
    render, seed, check = df.row(0, named=True), df.row(1, named=True), df.row(2, named=True)
    assert render["time_s"] == 0.1 and render["cameras"] == 6
    assert seed["init"] == "fm-2" and seed["spread_rad"] == 0.3 and "initializer" not in df.columns
    assert check["render_time_s"] == 1.0
