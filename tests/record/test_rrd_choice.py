"""`Recorder(rrd=...)`: all | failures (only the problems the pipeline ends as failed) | none; the
MCAP holds every problem whatever the choice."""

import numpy as np
import pytest

from fmlog.errors import RecordingError
from fmlog.record import Recorder
from fmlog.record.read import iter_bundles, mcap_paths, read_metadata
from fmlog.record import topics as tp
from fmlog.scene.types import Obstacle, Problem
from rrd_rows import rrd_problem_ids, rrd_rows

TABLE = Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table")


def _problem(seed: int) -> Problem:
    return Problem(1, seed, (TABLE,), np.zeros(6), np.full(6, 0.5))


def _record(tmp_path, rrd: str, outcomes: list) -> Recorder:
    """Problems seed 0, 1, ... each with a scene, 3 optimizer iterations and a metrics row; outcome
    True/False is passed to end_problem (None: the problem is never ended)."""
    with Recorder(tmp_path, "run", rrd=rrd) as rec:
        buf = np.zeros(4)  # reused between iterations, as an optimizer's history buffer might be
        for seed, failed in enumerate(outcomes):
            p = _problem(seed)
            with rec.set_problem(p.problem_id):
                rec.scene(p)
                with rec.stage("optimize"):
                    for it in range(3):
                        buf[:] = 10 * seed + it
                        rec.iterate(it, buf, {"goal": buf + 0.5})
                rec.metrics("problem", {"seed": seed})
                if failed is not None:
                    rec.end_problem(failed=failed)
    return rec


def test_failures_keeps_exactly_the_failed_problems_and_the_mcap_keeps_all(tmp_path):
    _record(tmp_path, "failures", [True, False, None, False, True])
    ids = [_problem(s).problem_id for s in range(5)]
    assert rrd_problem_ids(tmp_path / "run.rrd") == [ids[0], ids[2], ids[4]]  # never ended (2): kept
    boxes = rrd_rows(tmp_path / "run.rrd", "/scene/obstacles/boxes")
    assert sorted(r["problem"] for r in boxes) == [1, 3, 5]  # the run's problem numbers, gaps for the dropped
    cost = sorted((r for r in rrd_rows(tmp_path / "run.rrd", "/optimize/iterate/cost") if r.get("Scalars:scalars")),
                  key=lambda r: r["opt_iter"])
    # values as they were at each call, though the caller overwrote its buffer afterwards
    assert [r["Scalars:scalars"][0] for r in cost] == [0, 1, 2, 20, 21, 22, 40, 41, 42]
    assert [b.attrs["problem_id"] for b in iter_bundles(mcap_paths(tmp_path), tp.SCENE_PROBLEM)] == ids
    assert read_metadata(tmp_path / "run.mcap")["rrd"] == "failures"


def test_all_keeps_every_problem_whatever_end_problem_says(tmp_path):
    _record(tmp_path, "all", [True, False, False])
    assert rrd_problem_ids(tmp_path / "run.rrd") == [_problem(s).problem_id for s in range(3)]
    assert read_metadata(tmp_path / "run.mcap")["rrd"] == "all"


def test_none_writes_no_rrd(tmp_path):
    rec = _record(tmp_path, "none", [True, False])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    assert rec.paths == [tmp_path / "run.mcap"]
    assert read_metadata(tmp_path / "run.mcap")["rrd"] == "none"
    assert len(list(iter_bundles(mcap_paths(tmp_path), tp.SCENE_PROBLEM))) == 2


def test_failures_with_nothing_failed_is_a_valid_rrd_with_no_problem(tmp_path):
    from fmlog.record import repair

    _record(tmp_path, "failures", [False, False])
    assert rrd_problem_ids(tmp_path / "run.rrd") == []
    assert rrd_rows(tmp_path / "run.rrd", tp.RUN_METADATA)  # still the run's metadata
    assert [s.state for s in repair.verify(tmp_path)] == ["complete", "complete"]


def test_a_bad_choice_is_refused_before_any_file_is_written(tmp_path):
    with pytest.raises(RecordingError, match=r"Recorder.rrd = 'some': allowed all, failures, none"):
        Recorder(tmp_path / "x", "run", rrd="some")
    assert not (tmp_path / "x").exists()
