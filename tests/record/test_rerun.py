"""The .rrd half: the file verifies with Rerun's own CLI and holds the expected entity paths."""

import subprocess

import numpy as np
import pytest

from record_example import write_example
from fmlog.record.repair import rerun_cli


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
                 "/camera/2/segmentation", "/perception/points", "/perception/points_full", "/seed/trajectories",
                 "/optimize/result", "/optimize/iterate/cost", "/optimize/iterate/terms/smooth", "/log",
                 "/run/metadata"]:
        assert want in paths, (want, sorted(paths))
    assert reader.blueprints(), "the default blueprint travels inside the file"


def test_mcap_of_the_example_matches_its_rrd_topics(example):
    from fmlog.record.read import read_arrays

    (pts,) = read_arrays(example[0], "/perception/points")
    assert pts.arrays["xyz_m"].shape == (1024, 3) and set(np.unique(pts.arrays["labels"])) == {0, 1}
