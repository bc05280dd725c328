"""A shard is one file whatever its size: one MCAP channel per topic, a problem a time window of it."""

import warnings

from fmlog.batch import worker as sh
from fmlog.record import topics as tp
from fmlog.record.read import mcap_paths, problem_windows, read_arrays, read_metrics


def _shard(tmp_path, problems: int):
    names = ["gen-x-w0", "gen-x-w1"]
    rec = sh.shard_recorder(tmp_path, names, 1, {"command": "test"}, rrd="none")
    for i in range(problems):
        with rec.set_problem(f"p{i}"):
            rec.metrics("check", {"success": i % 2 == 0})
            rec.log(f"line of p{i}")
        assert rec._problem_index == 2 + 2 * i  # worker 1 of 2: problems 2, 4, 6, ...
    rec.log("after every problem")
    rec.close()
    return tmp_path / "gen-x-w1.mcap"


def test_a_shard_of_many_problems_is_one_file_with_one_channel_per_topic(tmp_path):
    from mcap.reader import make_reader

    path = _shard(tmp_path, 1_200)  # more problems than the 16-bit channel ids once allowed per file
    assert [p.name for p in mcap_paths(tmp_path)] == ["gen-x-w1.mcap"]
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = sorted(c.topic for c in summary.channels.values())
    assert topics == sorted({tp.METRICS, tp.LOG, tp.PROBLEM})  # each topic once, whatever the problems
    assert sorted(read_metrics(path)["problem_id"].to_list()) == sorted(f"p{i}" for i in range(1_200))
    logs = {b.attrs["text"]: b.problem_id for b in read_arrays(path, tp.LOG)}
    assert len(logs) == 1_201
    assert all(pid == text.rsplit(" ", 1)[1] for text, pid in logs.items() if text.startswith("line of"))
    assert logs["after every problem"] == ""  # outside every window


def test_one_problem_is_a_time_range_of_the_file(tmp_path):
    path = _shard(tmp_path, 5)
    windows = problem_windows(path)
    (first, last), = windows.of("p3")
    assert first <= last
    [b] = read_arrays(path, tp.LOG, problem_id="p3")
    assert first <= b.log_time_ns <= last and b.problem_id == "p3"


def test_a_file_cut_before_its_summary_still_says_whose_message_is_whose(tmp_path):
    path = _shard(tmp_path, 400)
    data = path.read_bytes()
    cut = tmp_path / "cut" / "gen-x-w1.mcap"
    cut.parent.mkdir()
    cut.write_bytes(data[: int(len(data) * 0.4)])
    assert problem_windows(cut) is None  # the summary is gone: the /problem messages say it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        logs = read_arrays(cut, tp.LOG)
    assert len(logs) > 10 and all(b.problem_id == b.attrs["text"].rsplit(" ", 1)[1] for b in logs)
