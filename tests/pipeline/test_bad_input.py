"""Issue 18 defects 1, 8-11 and issue 24: every bad input gets one line and exit 2, before anything is written.

One real plan (2 seeds, 2 iterations) is made once (the `work` fixture, conftest.py); every other
case fails in validation, so the table runs in seconds. Each case also asserts that its --out was
not created, that the line is at most 1,000 characters, and that no file of the folder changed (md5).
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
from fmlog.outputs import in_use

from conftest import PLAN


CASES = [  # (defect, argv with {w} for the work folder, fragment of the one line printed)
    ("9 invalid UTF-8", PLAN + ["{w}/utf8.json", "--out", "{w}/B"], "not UTF-8"),
    ("9 .npz renamed .npy", ["check", "{w}/p.json", "{w}/npz.npy"], ".npz archive"),
    ("9 --seed -1", PLAN + ["{w}/p.json", "--seed", "-1", "--out", "{w}/B"], "--seed: PlanConfig.run_seed = -1"),
    ("9 --seeds 1e9", PLAN + ["{w}/p.json", "--num-seeds", "1000000000", "--out", "{w}/B"], "--num-seeds"),
    ("9 --out a file", PLAN + ["{w}/p.json", "--out", "{w}/afile"], "is a file"),
    ("9 --out under a file", PLAN + ["{w}/p.json", "--out", "{w}/afile/run"], "is a file"),
    ("9 --out unwritable", PLAN + ["{w}/p.json", "--out", "/proc/fmlog-run"], "cannot write"),
    ("1 --out a folder of other files", PLAN + ["{w}/p.json", "--out", "{w}/notes"], "is not an fmlog plan folder"),
    ("10 complex trajectory", ["check", "{w}/p.json", "{w}/complex.npy"], "real numbers"),
    ("10 string trajectory", ["check", "{w}/p.json", "{w}/strings.npy"], "real numbers"),
    ("10 box of 1e300 m", ["check", "{w}/huge.json", "{w}/ok.npy"], "<= 100 m"),
    ("10 obstacle 1000 km away", ["check", "{w}/far.json", "{w}/ok.npy"], "<= 100 m"),
    ("11 100,000 obstacles", ["check", "{w}/many.json", "{w}/ok.npy"], "at most 1,000"),
    ("1 bad device", PLAN + ["{w}/p.json", "--device", "gpu", "--out", "{w}/B"], "--device"),
    ("1 missing checkpoint", PLAN + ["{w}/p.json", "--init", "fm-2", "--checkpoints", "{w}/none",
                                     "--out", "{w}/B"], "--checkpoints"),
    ("4 scene seed", ["scene", "--env", "1", "--seed", "-1", "--out", "{w}/B.json"], "--seed"),
    ("4 generate --out file", ["generate", "--env", "1", "--preset", "smoke", "--out", "{w}/afile"], "is a file"),
    ("4 generate size", ["generate", "--env", "1", "--preset", "smoke", "--problems", "1000000000", "--out", "{w}/B"],
     "--problems"),
    ("4 generate workers", ["generate", "--env", "1", "--preset", "smoke", "--workers", "100000", "--out", "{w}/B"],
     "--workers"),
    ("4 dataset --out folder", ["dataset", "{w}/A", "--out", "{w}/A"], "is a folder"),
    ("4 dataset --out type", ["dataset", "{w}/A", "--out", "{w}/B.csv"], ".parquet"),
    ("4 train epochs", ["train", "{w}/A", "--model", "fm", "--preset", "tiny", "--epochs", "0",
                        "--out", "{w}/B"], "--epochs"),
    ("4 train device", ["train", "{w}/A", "--model", "fm", "--preset", "tiny", "--device", "gpu",
                        "--out", "{w}/B"], "--device"),
    ("4 train --out file", ["train", "{w}/A", "--model", "fm", "--preset", "tiny", "--out", "{w}/afile"],
     "is a file"),
    ("4 eval seeds", ["eval", "{w}/A", "--num-seeds", "1000000000", "--out", "{w}/B"], "--num-seeds"),
    ("4 eval budget", ["eval", "{w}/A", "--budgets", "0,1000000000", "--out", "{w}/B"], "--budgets"),
    ("4 eval --out file", ["eval", "{w}/A", "--out", "{w}/afile"], "is a file"),
    ("4 eval checkpoints", ["eval", "{w}/A", "--checkpoints", "{w}/none", "--out", "{w}/B"], "--checkpoints"),
    ("4 tables --out file", ["tables", "{w}/A", "--out", "{w}/afile"], "is a file"),
    ("4 tables of a file", ["tables", "{w}/afile"], "is a file"),
    ("4 replay of a file", ["replay", "{w}/afile"], "no such run folder"),
    ("4 verify nothing", ["recordings", "verify", "{w}/none"], "no such"),
    ("4 demo init", ["demo", "--init", "bogus", "--out", "{w}/B"], "bogus"),
    # issue 24: unbounded inputs
    ("24 fm-100000000", PLAN + ["{w}/p.json", "--init", "fm-100000000", "--out", "{w}/B"], "K = 1..64"),
    ("24 fm-<5,000 digits>", PLAN + ["{w}/p.json", "--init", "fm-" + "9" * 5000, "--out", "{w}/B"],
     "K = 1..64"),
    ("24 --env 1..300000000", ["generate", "--env", "1..300000000", "--preset", "smoke", "--out", "{w}/B"],
     "families are 1..7"),
    ("24 problem /dev/zero", ["check", "/dev/zero", "{w}/ok.npy"], "is a device, not a regular file"),
    ("24 problem FIFO", PLAN + ["{w}/fifo", "--out", "{w}/B"], "is a FIFO, not a regular file"),
    ("24 trajectory FIFO", ["check", "{w}/p.json", "{w}/fifo"], "is a FIFO, not a regular file"),
    ("24 --num-points 1e8", ["train", "{w}/A", "--model", "fm", "--preset", "tiny", "--num-points",
                             "100000000", "--out", "{w}/B"], "--num-points 100000000: allowed 1..4,096"),
    ("24 checkpoint latent_dim 400,000", PLAN + ["{w}/p.json", "--init", "fm-2", "--checkpoints",
                                                 "{w}/ck_big", "--out", "{w}/B"], "latent_dim=400000"),
    # issue 24: tracebacks before
    ("24 JSON 100k deep", ["check", "{w}/deep.json", "{w}/ok.npy"], "nested deeper than 64"),
    ("24 5,000-digit integer", ["check", "{w}/bigint.json", "{w}/ok.npy"], "is out of range"),
    ("24 10**400 coordinate", ["check", "{w}/e400.json", "{w}/ok.npy"], "is out of range"),
    ("24 empty .npy", ["check", "{w}/p.json", "{w}/empty.npy"], "empty file"),
    ("24 .npy header of 6e11", ["check", "{w}/p.json", "{w}/claim.npy"], "shape (100000000000, 6); expected (T, 6)"),
    ("24 checkpoint.json []", PLAN + ["{w}/p.json", "--init", "fm-2", "--checkpoints", "{w}/ck_list",
                                      "--out", "{w}/B"], "must hold a JSON object"),
    ("24 normaliser of 5", PLAN + ["{w}/p.json", "--init", "fm-2", "--checkpoints", "{w}/ck_norm5",
                                   "--out", "{w}/B"], "'normalizer' has 5 entries"),
    ("24 replay, config.json junk", ["replay", "{w}/cfg_junk"], "malformed JSON"),
    ("24 replay, config.json types", ["replay", "{w}/cfg_badtype"], "not the config of a plan"),
    ("24 duplicate key", ["check", "{w}/dup.json", "{w}/ok.npy"], 'key "env" appears twice'),
    ("24 lone surrogate", ["check", "{w}/surrogate.json", "{w}/ok.npy"], "lone surrogate"),
    ("24 10 MB field name", ["check", "{w}/bigname.json", "{w}/ok.npy"], "(10,000,013 characters)"),
    ("24 --dt 1e-300", ["check", "{w}/p.json", "{w}/ok.npy", "--dt", "1e-300"], "--dt: CheckConfig.dt_s = 1e-300"),
    # issue 24: outputs
    ("24 --out a symlink", PLAN + ["{w}/p.json", "--out", "{w}/L"], "is a symbolic link"),
    ("24 --out in a symlink loop", PLAN + ["{w}/p.json", "--out", "{w}/loop1/run"], "cannot be resolved"),
    ("24 --out run.sh+notes+data", PLAN + ["{w}/p.json", "--out", "{w}/foreign"],
     "is not an fmlog plan folder"),
    ("24 --out config.json+src", PLAN + ["{w}/p.json", "--out", "{w}/project"],
     "is not an fmlog plan folder"),
    ("24 salvage --out existing", ["recordings", "salvage", "{w}/A/run.mcap", "--out", "{w}/afile"], "exists"),
    ("24 --ship-to a foreign folder", ["train", "{w}/A", "--model", "fm", "--preset", "tiny", "--ship",
                                       "--ship-to", "{w}/shipto", "--out", "{w}/B"], "is not a checkpoint folder"),
]


def _md5s(folder: Path) -> dict[str, str]:
    import hashlib

    return {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink() and p.stat().st_size < 5_000_000}


@pytest.mark.parametrize("defect,argv,fragment", CASES, ids=[c[0] for c in CASES])
def test_one_line_and_exit_2_before_any_write(work, capsys, defect, argv, fragment):
    argv = [a.replace("{w}", str(work)) for a in argv]
    capsys.readouterr()
    before = _md5s(work)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and len(err[0]) <= 1000, [e[:1000] for e in err]
    assert not (work / "B").exists() and not [p for p in work.iterdir() if p.name.startswith(".B.")]
    assert _md5s(work) == before  # nothing it was given, nor anything beside it, changed
    assert [p.name for p in (work / "notes").iterdir()] == ["thesis.tex"]


@pytest.mark.parametrize("typo", [["--init", "bogus"], ["--device", "cuda:7"], ["--init", "fm-2", "--checkpoints", "x"]])
def test_a_mistyped_replan_leaves_the_run_untouched(work, capsys, typo):
    """Defect 1: the old run.mcap/.rrd stay byte-identical, verify says complete, replay works."""
    before = {p.name: p.read_bytes() for p in (work / "A").iterdir()}
    assert main(PLAN + [str(work / "p.json"), *typo, "--out", str(work / "A")]) == 2
    assert {p.name: p.read_bytes() for p in (work / "A").iterdir()} == before
    assert main(["recordings", "verify", str(work / "A")]) == 0


def test_a_replan_replaces_the_run_only_when_it_finished(work, tmp_path):
    """A killed re-plan leaves the old run; the next plan removes the killed one's leftovers (defect 8)."""
    shutil.copytree(work / "A", tmp_path / "A")
    before = (tmp_path / "A" / "run.mcap").read_bytes()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "fmlog.cli", *PLAN[:1], str(work / "p.json"),
                             "--num-seeds", "10", "--iters", "500", "--out", str(tmp_path / "A")], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # until the planner has written a chunk or two (64 KiB each: the cameras come first); generous, for a
    # loaded machine: the planner's start (torch, pybullet) alone took over a minute under a load of 6 on 2 cores
    deadline, part = time.time() + 600, None
    while time.time() < deadline and proc.poll() is None and not (part and part.stat().st_size > 100_000):
        part = next((s / ".run.mcap.part" for s in tmp_path.glob(".A.partial-*") if (s / ".run.mcap.part").exists()),
                    None)
        time.sleep(0.05)
    assert proc.poll() is None, f"the planner ended (exit {proc.returncode}) before it could be killed mid-run"
    assert part is not None and part.stat().st_size > 100_000, "the planner wrote no recording within 600 s"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert part.exists() and (tmp_path / "A" / "run.mcap").read_bytes() == before
    assert part.parent.name.startswith(f".A.partial-{proc.pid}-")
    assert main(["recordings", "salvage", str(part.parent)]) == 0
    deadline = time.time() + 300  # the killed planner's writer process finishes its files, then lets go of the
    while in_use(part.parent) and time.time() < deadline:  # folder (over 10 s under a load of 6 on 2 cores)
        time.sleep(0.05)
    assert not in_use(part.parent), "the killed planner's writer still holds its folder after 300 s"
    assert main(PLAN + [str(work / "p.json"), "--out", str(tmp_path / "A")]) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".A.")]
    names = sorted(p.name for p in (tmp_path / "A").iterdir())
    assert names == ["config.json", "fmlog-run.json", "mesh.ply", "problem.json", "run.mcap", "run.rrd"]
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


def test_replay_of_a_damaged_recording_says_so(work, tmp_path, capsys):
    """Issue 24: a replay from a run.mcap with a zeroed KiB a third of the way in (a chunk of camera
    messages; what replay reads survives) replays, and its JSON and stderr say the recording is
    corrupt and what to do."""
    shutil.copytree(work / "A", tmp_path / "A")
    run = tmp_path / "A" / "run.mcap"
    data = bytearray(run.read_bytes())
    mid = len(data) // 3
    data[mid:mid + 1024] = bytes(1024)
    run.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "A")]) == 0  # the chunk lost holds none of what replay reads
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["recording"] == "corrupt" and "salvage" in out["warning"], out
    assert "fmlog replay: warning:" in captured.err and "corrupt" in captured.err
    capsys.readouterr()
    assert main(["replay", str(work / "A")]) == 0  # an intact run: complete, no warning
    clean = capsys.readouterr()
    assert json.loads(clean.out)["recording"] == "complete" and "warning" not in clean.err


def test_eval_refuses_a_provenance_that_is_not_an_object(smoke_dataset, tmp_path, capsys):
    """Issue 24: PROVENANCE.json = [1, 2, 3] beside a good checkpoint is one line and exit 2, before any write."""
    shipped = Path(__file__).resolve().parents[2] / "fmlog" / "seed" / "checkpoints" / "fm"
    shutil.copytree(shipped, tmp_path / "ck" / "fm")
    (tmp_path / "ck" / "fm" / "PROVENANCE.json").write_text("[1, 2, 3]")
    capsys.readouterr()
    assert main(["eval", str(smoke_dataset), "--init", "fm-2", "--checkpoints", str(tmp_path / "ck"),
                 "--no-progress", "--out", str(tmp_path / "E")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "PROVENANCE.json: must hold a JSON object" in err[0], err
    assert not (tmp_path / "E").exists()
