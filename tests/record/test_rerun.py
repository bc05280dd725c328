"""The .rrd half: the file verifies with Rerun's own CLI and holds the expected entity paths."""

import subprocess

import numpy as np
import pytest

from record_example import write_example
from fmlog.record.rrd_check import rerun_cli


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    return write_example(tmp_path_factory.mktemp("ex"))


def test_rrd_verifies(example):
    cli = rerun_cli()
    assert cli is not None
    out = subprocess.run([cli, "rrd", "verify", str(example[1])], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_rrd_has_the_expected_entity_paths(example):
    from rerun.chunk import RrdReader

    reader = RrdReader(example[1])
    (store,) = reader.recordings()
    paths = {str(c.entity_path) for c in reader.stream(store=store)}
    for want in ["/scene/obstacles/boxes", "/scene/robot", "/scene/goal", "/camera/0", "/camera/0/depth",
                 "/camera/2/segmentation", "/perception/points", "/perception/points_full", "/seed/trajectories/0",
                 "/optimize/result/0", "/optimize/iterate/cost", "/optimize/iterate/terms/smooth", "/log",
                 "/run/metadata"]:
        assert want in paths, (want, sorted(paths))
    assert reader.blueprints(), "the default blueprint travels inside the file"


def test_mcap_of_the_example_matches_its_rrd_topics(example):
    from fmlog.record.read import read_arrays

    (pts,) = read_arrays(example[0], "/perception/points")
    assert pts.arrays["xyz_m"].shape == (1024, 3) and set(np.unique(pts.arrays["labels"])) == {0, 1}


def _rows(path, entity):
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    (store,) = reader.recordings()
    rows = []
    for c in reader.stream(store=store):
        if str(c.entity_path) == entity:
            b = c.to_record_batch()  # sequence timelines and components (log_time is a timestamp: left out)
            rows += b.select([f.name for f in b.schema if "timestamp" not in str(f.type)]).to_pylist()
    return store, rows


def test_cost_series_are_named_and_problems_lie_on_one_timeline(tmp_path):
    """Cost plots name seed and term; a recording of many problems numbers them on the problem
    timeline, and the shards of one run share one Rerun recording id (a folder opens as one view)."""
    from fmlog.record import Recorder
    from fmlog.scene.types import Obstacle, Problem

    for k in range(2):  # two shards of one run
        with Recorder(tmp_path, f"eval-x-w{k}", rerun_recording="eval-x") as rec:
            rec.number_problems(k + 1, 2)
            for j in range(2):
                p = Problem(1, 10 * k + j, (Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table"),),
                            np.zeros(6), np.full(6, 0.5))
                with rec.set_problem(p.problem_id):
                    rec.scene(p)
                    with rec.stage("optimize"):
                        for it in range(3):
                            rec.iterate(it, np.arange(4.0) + it, {"goal": np.ones(4), "collision": np.zeros(4)})
    store, cost = _rows(tmp_path / "eval-x-w1.rrd", "/optimize/iterate/cost")
    assert store.recording_id == "eval-x" == _rows(tmp_path / "eval-x-w0.rrd", "/optimize/iterate/cost")[0].recording_id
    names = [r["SeriesLines:names"] for r in cost if "SeriesLines:names" in r]
    assert names == [[f"seed {i}" for i in range(4)]]
    values = [r for r in cost if "Scalars:scalars" in r]
    assert [r["problem"] for r in values] == [2, 2, 2, 4, 4, 4]  # shard 1 holds the run's problems 2 and 4
    assert [r["opt_iter_local"] for r in values] == [0, 1, 2] * 2 and values[1]["Scalars:scalars"] == [1, 2, 3, 4]
    _, goal = _rows(tmp_path / "eval-x-w1.rrd", "/optimize/iterate/terms/goal")
    assert [r["SeriesLines:names"] for r in goal if "SeriesLines:names" in r] == [[f"goal seed {i}" for i in range(4)]]
    _, boxes = _rows(tmp_path / "eval-x-w1.rrd", "/scene/obstacles/boxes")
    assert sorted(r["problem"] for r in boxes if "problem" in r) == [2, 4]  # the scene per problem, not static
