"""A small two-format recording made once per session (scene, cameras, points, iterations, verdict)."""

import numpy as np
import pytest

from fmlog.record import Recorder
from record_example import example_problem


def write_small_run(d, name="run"):
    """~100 KB MCAP in several chunks + .rrd: /scene/*, 3 cameras, clouds, 30 iterations, /check/verdict."""
    rng = np.random.default_rng(0)
    with Recorder(d, name=name, metadata={"config": {"a": 1}}) as rec:
        with rec.set_problem("p1"):
            with rec.stage("scene"):
                rec.scene(example_problem())
            for i in range(3):
                with rec.stage("render"):
                    rec.camera(i, rng.random((48, 64), dtype=np.float32),
                               rng.integers(0, 3, (48, 64)).astype(np.int32), np.eye(3), np.eye(4))
                    rec.points("/perception/points", rng.random((2048, 3), dtype=np.float32), rng.integers(0, 2, 2048))
            with rec.stage("optimize"):
                for it in range(30):
                    rec.iterate(it, rng.random(4), {"smooth": rng.random(4)})
            rec.arrays("/check/verdict", {"ok": True}, feasible=np.ones(4, bool))
            rec.metrics("check", {"success": True})
    return d / f"{name}.mcap", d / f"{name}.rrd"


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    return write_small_run(tmp_path_factory.mktemp("small"))
