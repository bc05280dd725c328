"""Recordings made before one channel per topic (one channel per topic and problem, the problem in
the channel's metadata) still read: the small legacy path of `fmlog.record.read.iter_owned`."""

from pathlib import Path

from fmlog.record import repair
from fmlog.record import topics as tp
from fmlog.record.read import problem_windows, read_arrays, read_metadata, read_metrics

LEGACY = Path(__file__).parent / "fixtures" / "legacy-channel-per-problem.mcap"  # made by fixtures/make_legacy.py


def test_a_legacy_recording_reads_with_its_problems():
    assert problem_windows(LEGACY) is None  # no windows: the channels name the problems
    assert read_metadata(LEGACY)["command"] == "test"
    obstacles = read_arrays(LEGACY, tp.SCENE_OBSTACLES)  # foxglove: the problem comes from the channel
    assert [b.problem_id for b in obstacles] == ["env7-seed0", "env7-seed1"]
    logs = read_arrays(LEGACY, tp.LOG, problem_id="env7-seed1")
    assert [b.attrs["text"] for b in logs] == ["problem 1"]
    expert = read_arrays(LEGACY, tp.DATASET_EXPERT)
    assert [int(b.arrays["trajectory_rad"][0, 0]) for b in expert] == [0, 1]
    assert [b.problem_id for b in expert] == ["env7-seed0", "env7-seed1"]
    m = read_metrics(LEGACY).sort("problem_id")
    assert m["problem_id"].to_list() == ["env7-seed0", "env7-seed1"] and m["cost"].to_list() == [1.5, 2.5]


def test_a_legacy_recording_verifies_complete():
    (state,) = repair.verify(LEGACY)
    assert state.state == "complete" and repair.exit_code([state]) == 0
