"""Torn recordings: a file cut at 50 %, a process killed with SIGKILL; verify, salvage, read on."""

import json
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from fmlog.cli import main
from fmlog.errors import RecordingError
from fmlog.record import Recorder
from fmlog.record.read import read_arrays
from fmlog.record.repair import salvage, scan_file, verify


def _write(d, n=200):
    rng = np.random.default_rng(0)
    clouds = [rng.random((1024, 3), dtype=np.float32) for _ in range(n)]
    with Recorder(d, name="full", rerun=False, compression="none") as rec:
        for i, c in enumerate(clouds):
            rec.arrays("/dataset/expert", {"i": i}, cloud=c)
    return d / "full.mcap", clouds


def test_truncated_file_salvages_every_complete_chunk(tmp_path):
    path, clouds = _write(tmp_path)
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(UserWarning, match=r"cut\.mcap: truncated recording: read \d+ intact messages"):
        got = read_arrays([cut, path], "/dataset/expert")
    n_cut = len(got) - len(clouds)
    # each 12 KiB message sits in 64 KiB chunks: half the file holds nearly half the messages
    assert len(clouds) // 2 - 8 <= n_cut < len(clouds) // 2
    for b in got[:n_cut]:
        assert np.array_equal(b.arrays["cloud"], clouds[b.attrs["i"]])
    assert [b.attrs["i"] for b in got[:n_cut]] == list(range(n_cut))
    st = scan_file(cut)
    assert st.state == "truncated" and st.readable == n_cut and st.lost is None  # what followed the cut is unknown
    (out,) = salvage(cut)
    assert out.kept == n_cut and out.out == str(tmp_path / "cut.salvaged.mcap")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = read_arrays(tmp_path / "cut.salvaged.mcap", "/dataset/expert")
    assert [b.attrs["i"] for b in again] == list(range(n_cut))


def test_garbage_file_is_corrupt(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap at all" * 10)
    assert scan_file(bad).state == "corrupt"
    with pytest.raises(RecordingError, match="not a readable MCAP"):
        read_arrays(bad, "/x")
    with pytest.raises(RecordingError, match="no such"):
        read_arrays(tmp_path / "missing.mcap", "/x")


CHILD = """
import sys, numpy as np
from fmlog.record import Recorder
rec = Recorder(sys.argv[1], name="killed", metadata={"config": {"k": 1}})
rng = np.random.default_rng(0)
i = 0
while True:
    with rec.stage(f"s{i}"):
        rec.points("/perception/points", rng.random((1024, 3), dtype=np.float32), np.zeros(1024, int))
        rec.arrays("/dataset/expert", {"i": i}, q=np.full((128, 6), i, np.float32))
    if i == 60:
        print("ready", flush=True)
    i += 1
"""


def test_sigkill_leaves_a_salvageable_part_file(tmp_path, capsys):
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    part = tmp_path / ".killed.mcap.part"
    assert part.exists() and not (tmp_path / "killed.mcap").exists()
    assert (tmp_path / ".killed.rrd.part").exists()
    states = {s.path: s for s in verify(tmp_path)}
    st = states[str(part)]
    assert st.state == "unfinished" and st.readable > 60
    assert states[str(tmp_path / ".killed.rrd.part")].state == "unfinished"
    assert main(["recordings", "verify", str(tmp_path)]) == 3  # unfinished: not all complete
    assert "unfinished" in capsys.readouterr().out
    assert main(["recordings", "verify", "--json", str(tmp_path)]) == 3
    out = capsys.readouterr().out
    report = json.loads(out)
    assert any(f["state"] == "unfinished" and f["path"].endswith(".killed.mcap.part") for f in report["files"])
    assert "unfinished" in out
    assert main(["recordings", "salvage", str(part), "--out", str(tmp_path / "s.mcap")]) == 0
    got = read_arrays(tmp_path / "s.mcap", "/dataset/expert")
    assert [b.attrs["i"] for b in got] == list(range(len(got))) and len(got) > 60
    assert all(np.all(b.arrays["q"] == b.attrs["i"]) for b in got)
