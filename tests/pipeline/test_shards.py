"""A worker's shard moves on to a new file before MCAP's 16-bit channel ids run out."""

import pytest

from fmlog.errors import RecordingError
from fmlog.batch import worker as sh
from fmlog.record import mcap_stream
from fmlog.record.read import mcap_paths, read_metrics


def test_a_worker_starts_a_new_file_every_max_problems_and_readers_see_every_problem(tmp_path, monkeypatch):
    monkeypatch.setattr(sh, "MAX_PROBLEMS_PER_SHARD", 2)
    names = ["gen-x-w0", "gen-x-w1"]
    files = sh.ShardFiles(lambda part: sh.shard_recorder(tmp_path, names, 1, {"command": "test"}, part))
    for i in range(5):
        rec = files.next()
        with rec.set_problem(f"p{i}"):
            rec.metrics("check", {"success": i % 2 == 0})
        assert rec._problem_index == 2 + 2 * i  # worker 1 of 2: problems 2, 4, 6, ... across its files
    files.close()
    paths = sorted(p.name for p in mcap_paths(tmp_path))
    assert paths == ["gen-x-w1-1.mcap", "gen-x-w1-2.mcap", "gen-x-w1.mcap"]
    assert sorted(p.name for p in tmp_path.glob("*.rrd")) == ["gen-x-w1-1.rrd", "gen-x-w1-2.rrd", "gen-x-w1.rrd"]
    df = read_metrics(mcap_paths(tmp_path))
    assert sorted(df["problem_id"].to_list()) == [f"p{i}" for i in range(5)]


def test_a_file_out_of_channel_ids_says_what_to_do(tmp_path, monkeypatch):
    from fmlog.record import Recorder

    monkeypatch.setattr(mcap_stream, "MAX_CHANNELS", 3)
    with pytest.raises(RecordingError, match="at most 3 channels"):
        with Recorder(tmp_path, "run", rerun=False) as rec:
            for i in range(10):
                with rec.set_problem(f"p{i}"):
                    rec.metrics("check", {"success": True})
