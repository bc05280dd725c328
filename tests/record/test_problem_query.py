"""Reading one problem of a many-problem recording is a time-range query on the file's chunk index."""

import numpy as np

from fmlog.record import Recorder, read_arrays
from fmlog.record import mcap_check


def _write(d, problems=20):
    rng = np.random.default_rng(0)
    with Recorder(d, name="run", rerun=False, writer="inline") as rec:
        for k in range(problems):
            with rec.set_problem(f"p{k:02d}"):
                # 96 KiB per problem: more than one 64 KiB chunk each, so problems own their chunks
                rec.arrays("/dataset/expert", {"k": k}, q=rng.random((96, 128), dtype=np.float64))
                rec.metrics("check", {"success": bool(k % 2)})
    return d / "run.mcap"


def test_one_problem_reads_only_the_chunks_of_its_window(tmp_path, monkeypatch):
    path = _write(tmp_path)
    every = read_arrays(path, "/dataset/expert")
    assert [b.problem_id for b in every] == [f"p{k:02d}" for k in range(20)]
    opened = []
    real = mcap_check.chunk_records
    monkeypatch.setattr(mcap_check, "chunk_records", lambda chunk: opened.append(chunk) or real(chunk))
    (one,) = read_arrays(path, "/dataset/expert", problem_id="p07")
    assert one.problem_id == "p07" and one.attrs["k"] == 7
    assert np.array_equal(one.arrays["q"], every[7].arrays["q"])
    few = len(opened)
    opened.clear()
    read_arrays(path, "/dataset/expert")
    assert 1 <= few <= 3 and len(opened) >= 20, (few, len(opened))
    assert read_arrays(path, "/dataset/expert", problem_id="nope") == []
