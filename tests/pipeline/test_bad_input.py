"""Issue 18 defects 1, 8-11: every bad input gets one line and exit 2, before anything is written.

One real plan (2 seeds, 2 iterations) is made once; every other case fails in validation, so the
table runs in seconds. Each case also asserts that its --out was not created.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fmlog.cli import main

PLAN = ["plan", "--seeds", "2", "--iters", "2"]


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    w = tmp_path_factory.mktemp("bad")
    assert main(["scene", "--env", "1", "--seed", "0", "--out", str(w / "p.json")]) == 0
    assert main(PLAN + ["--problem", str(w / "p.json"), "--out", str(w / "A")]) == 0
    p = json.loads((w / "p.json").read_text())
    first = p["obstacles"][0]
    (w / "utf8.json").write_bytes((w / "p.json").read_bytes().replace(b'"table"', b'"t\xffble"', 1))
    np.savez(w / "t.npz", q=np.zeros((128, 6)))
    (w / "t.npz").rename(w / "npz.npy")
    np.save(w / "complex.npy", np.zeros((128, 6), complex))
    np.save(w / "strings.npy", np.array([["a"] * 6] * 4))
    np.save(w / "ok.npy", np.zeros((128, 6)))
    for name, extra in (("huge", dict(first, name="huge", size_m=[1e300, 1e300, 1e300])),
                        ("far", dict(first, name="far", position_m=[1e6, 0.0, 0.0]))):
        (w / f"{name}.json").write_text(json.dumps(dict(p, obstacles=p["obstacles"] + [extra])))
    many = [dict(first, name=f"o{i}", position_m=[5.0 + i * 1e-3, 5.0, 5.0]) for i in range(100_000)]
    (w / "many.json").write_text(json.dumps(dict(p, obstacles=many)))
    (w / "afile").write_text("x")
    (w / "notes").mkdir()
    (w / "notes" / "thesis.tex").write_text("not a run")
    return w


CASES = [  # (defect, argv with {w} for the work folder, fragment of the one line printed)
    ("9 invalid UTF-8", PLAN + ["--problem", "{w}/utf8.json", "--out", "{w}/B"], "not UTF-8"),
    ("9 .npz renamed .npy", ["check", "{w}/p.json", "{w}/npz.npy"], ".npz archive"),
    ("9 --seed -1", PLAN + ["--problem", "{w}/p.json", "--seed", "-1", "--out", "{w}/B"], "--seed: PlanConfig.run_seed = -1"),
    ("9 --seeds 1e9", PLAN + ["--problem", "{w}/p.json", "--seeds", "1000000000", "--out", "{w}/B"], "--seeds"),
    ("9 --out a file", PLAN + ["--problem", "{w}/p.json", "--out", "{w}/afile"], "is a file"),
    ("9 --out under a file", PLAN + ["--problem", "{w}/p.json", "--out", "{w}/afile/run"], "is a file"),
    ("9 --out unwritable", PLAN + ["--problem", "{w}/p.json", "--out", "/proc/fmlog-run"], "cannot write"),
    ("1 --out a folder of other files", PLAN + ["--problem", "{w}/p.json", "--out", "{w}/notes"], "not a run folder"),
    ("10 complex trajectory", ["check", "{w}/p.json", "{w}/complex.npy"], "real numbers"),
    ("10 string trajectory", ["check", "{w}/p.json", "{w}/strings.npy"], "real numbers"),
    ("10 box of 1e300 m", ["check", "{w}/huge.json", "{w}/ok.npy"], "<= 100 m"),
    ("10 obstacle 1000 km away", ["check", "{w}/far.json", "{w}/ok.npy"], "<= 100 m"),
    ("11 100,000 obstacles", ["check", "{w}/many.json", "{w}/ok.npy"], "at most 1,000"),
    ("1 bad device", PLAN + ["--problem", "{w}/p.json", "--device", "gpu", "--out", "{w}/B"], "--device"),
    ("1 missing checkpoint", PLAN + ["--problem", "{w}/p.json", "--init", "fm-2", "--checkpoints", "{w}/none",
                                     "--out", "{w}/B"], "--checkpoints"),
    ("4 scene seed", ["scene", "--env", "1", "--seed", "-1", "--out", "{w}/B.json"], "--seed"),
    ("4 generate --out file", ["generate", "--env", "1", "--preset", "smoke", "--out", "{w}/afile"], "is a file"),
    ("4 generate size", ["generate", "--env", "1", "--preset", "smoke", "--problems", "1000000000", "--out", "{w}/B"],
     "--problems"),
    ("4 generate workers", ["generate", "--env", "1", "--preset", "smoke", "--workers", "100000", "--out", "{w}/B"],
     "--workers"),
    ("4 dataset --out folder", ["dataset", "{w}/A", "--out", "{w}/A"], "is a folder"),
    ("4 dataset --out type", ["dataset", "{w}/A", "--out", "{w}/B.csv"], ".parquet"),
    ("4 train epochs", ["train", "--data", "{w}/A", "--model", "fm", "--preset", "tiny", "--epochs", "0",
                        "--out", "{w}/B"], "--epochs"),
    ("4 train device", ["train", "--data", "{w}/A", "--model", "fm", "--preset", "tiny", "--device", "gpu",
                        "--out", "{w}/B"], "--device"),
    ("4 train --out file", ["train", "--data", "{w}/A", "--model", "fm", "--preset", "tiny", "--out", "{w}/afile"],
     "is a file"),
    ("4 eval seeds", ["eval", "--data", "{w}/A", "--seeds", "1000000000", "--out", "{w}/B"], "--seeds"),
    ("4 eval budget", ["eval", "--data", "{w}/A", "--iters", "0,1000000000", "--out", "{w}/B"], "--iters"),
    ("4 eval --out file", ["eval", "--data", "{w}/A", "--out", "{w}/afile"], "is a file"),
    ("4 eval checkpoints", ["eval", "--data", "{w}/A", "--checkpoints", "{w}/none", "--out", "{w}/B"], "--checkpoints"),
    ("4 tables --out file", ["tables", "{w}/A", "--out", "{w}/afile"], "is a file"),
    ("4 tables of a file", ["tables", "{w}/afile"], "is a file"),
    ("4 replay of a file", ["replay", "{w}/afile"], "no such run folder"),
    ("4 verify nothing", ["recordings", "verify", "{w}/none"], "no such"),
    ("4 demo init", ["demo", "--inits", "bogus", "--out", "{w}/B"], "bogus"),
]


@pytest.mark.parametrize("defect,argv,fragment", CASES, ids=[c[0] for c in CASES])
def test_one_line_and_exit_2_before_any_write(work, capsys, defect, argv, fragment):
    argv = [a.replace("{w}", str(work)) for a in argv]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
    assert not (work / "B").exists() and not (work / ".B.partial").exists()
    assert [p.name for p in (work / "notes").iterdir()] == ["thesis.tex"]


@pytest.mark.parametrize("typo", [["--init", "bogus"], ["--device", "cuda:7"], ["--init", "fm-2", "--checkpoints", "x"]])
def test_a_mistyped_replan_leaves_the_run_untouched(work, capsys, typo):
    """Defect 1: the old run.mcap/.rrd stay byte-identical, verify says complete, replay works."""
    before = {p.name: p.read_bytes() for p in (work / "A").iterdir()}
    assert main(PLAN + ["--problem", str(work / "p.json"), *typo, "--out", str(work / "A")]) == 2
    assert {p.name: p.read_bytes() for p in (work / "A").iterdir()} == before
    assert main(["recordings", "verify", str(work / "A")]) == 0


def test_a_replan_replaces_the_run_only_when_it_finished(work, tmp_path):
    """A killed re-plan leaves the old run; the next plan removes the killed one's leftovers (defect 8)."""
    shutil.copytree(work / "A", tmp_path / "A")
    before = (tmp_path / "A" / "run.mcap").read_bytes()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "fmlog.cli", *PLAN[:1], "--problem", str(work / "p.json"),
                             "--seeds", "10", "--iters", "500", "--out", str(tmp_path / "A")], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    part = tmp_path / ".A.partial" / ".run.mcap.part"
    deadline = time.time() + 120
    while time.time() < deadline and not (part.exists() and part.stat().st_size > 100_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert part.exists() and (tmp_path / "A" / "run.mcap").read_bytes() == before
    assert main(["recordings", "salvage", str(tmp_path / ".A.partial")]) == 0
    assert main(PLAN + ["--problem", str(work / "p.json"), "--out", str(tmp_path / "A")]) == 0
    assert not (tmp_path / ".A.partial").exists()
    names = sorted(p.name for p in (tmp_path / "A").iterdir())
    assert names == ["config.json", "mesh.ply", "problem.json", "run.mcap", "run.rrd"]
    from fmlog.record import read_metrics

    assert read_metrics(tmp_path / "A")["run"].n_unique() == 1


def test_replay_reads_a_salvaged_copy(work, tmp_path, capsys):
    """Defect 8's second half: what salvage writes is what replay reads."""
    shutil.copytree(work / "A", tmp_path / "A")
    run = tmp_path / "A" / "run.mcap"
    data = run.read_bytes()
    run.write_bytes(data[: len(data) - 100])  # the summary is gone; every message chunk is intact
    assert main(["recordings", "salvage", str(run)]) == 0
    from fmlog.plan.run_dir import recording_path

    assert recording_path(tmp_path / "A") == tmp_path / "A" / "run.salvaged.mcap"
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "A")]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True
