"""Issue 24, nothing lost: no command deletes or truncates what is not its own, two writers of one
folder cannot interleave, and a killed writer leaves its files where its message says.

Every check of what must survive is an md5 of the bytes before and after. The race and the kill
use real processes: a planner run as a subprocess, a second writer in this process (or a child
holding a folder's lock), and the recording writer process killed alone.
"""

import hashlib
import json
import os
import resource
import signal
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmlog.cli import main
from conftest import PLAN

ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def md5s(folder: Path) -> dict[str, str]:
    """Relative path -> md5 of every file under `folder`."""
    return {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _foreign(tmp_path: Path, name: str, files: dict[str, str]) -> Path:
    d = tmp_path / name
    for rel, text in files.items():
        (d / rel).parent.mkdir(parents=True, exist_ok=True)
        (d / rel).write_text(text)
    return d


@pytest.mark.parametrize("files", [
    {"run.sh": "a", "notes.txt": "n", "data/big.csv": "d"},  # "run*" made it a run folder before
    {"config.json": "{}", "src/main.py": "print()"},  # config.json made it a run folder before
    {"problem.json": "{}", "run.mcap": "not ours"},  # a run's names, but no marker
], ids=["run.sh+notes+data", "config.json+src", "run-names-no-marker"])
def test_plan_refuses_a_folder_it_did_not_write(work, tmp_path, capsys, files):
    d = _foreign(tmp_path, "p", files)
    before = md5s(d)
    capsys.readouterr()
    assert main(PLAN + [str(work / "p.json"), "--out", str(d)]) == 2
    assert f"--out {d}: exists and is not an fmlog plan folder" in one_line(capsys)
    assert md5s(d) == before


def test_a_run_folder_with_a_foreign_file_is_refused_and_kept(work, tmp_path, capsys):
    shutil.copytree(work / "A", tmp_path / "A")
    (tmp_path / "A" / "notes.txt").write_text("mine")
    before = md5s(tmp_path / "A")
    assert main(PLAN + [str(work / "p.json"), "--out", str(tmp_path / "A")]) == 2
    assert "notes.txt" in one_line(capsys)
    assert md5s(tmp_path / "A") == before


def test_plan_out_dot_inside_a_run_folder_replans_it(work, tmp_path, monkeypatch, capsys):
    shutil.copytree(work / "A", tmp_path / "A")
    run = json.loads((tmp_path / "A" / "fmlog-run.json").read_text())["run"]
    monkeypatch.chdir(tmp_path / "A")
    assert main(PLAN + [str(work / "p.json"), "--out", "."]) == 0
    marker = json.loads((tmp_path / "A" / "fmlog-run.json").read_text())
    assert marker["kind"] == "plan" and marker["run"] != run
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".A.")]


@pytest.mark.parametrize("kind", ["link", "loop"])
def test_a_symlink_out_is_refused_before_any_work(work, tmp_path, capsys, kind):
    target = tmp_path / "real"
    shutil.copytree(work / "A", target)
    link = tmp_path / "L"
    if kind == "link":
        link.symlink_to(target)
        out = link
    else:
        (tmp_path / "x").symlink_to(tmp_path / "y")
        (tmp_path / "y").symlink_to(tmp_path / "x")
        out = tmp_path / "x" / "run"
    before = md5s(target)
    t0 = time.perf_counter()
    assert main(PLAN + [str(work / "p.json"), "--out", str(out)]) == 2
    line = one_line(capsys)
    assert ("is a symbolic link" if kind == "link" else "cannot be resolved") in line, line
    assert link.is_symlink() if kind == "link" else True
    assert md5s(target) == before and not [p for p in tmp_path.iterdir() if p.name.startswith(".L")]


def _full_disk(limit_bytes: int):
    """preexec_fn: files this process writes may not grow past `limit_bytes` (EFBIG: a full disk)."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return limit


def _fmlog_full(args, cwd: Path, limit_bytes: int) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fmlog.cli", *map(str, args)], cwd=cwd, env=ENV, text=True,
                          capture_output=True, preexec_fn=_full_disk(limit_bytes), timeout=300)


def test_scene_on_a_full_disk_leaves_the_old_file(work, tmp_path):
    old = tmp_path / "existing.json"
    old.write_bytes((work / "p.json").read_bytes())
    before = md5s(tmp_path)
    proc = _fmlog_full(["scene", "--env", "3", "--seed", "5", "--out", old], tmp_path, 1000)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and "File too large" in err[0], proc.stderr
    assert md5s(tmp_path) == before  # the old file whole, no temporary file left


def test_dataset_on_a_full_disk_is_one_line_and_leaves_nothing(smoke_dataset, tmp_path):
    (tmp_path / "d.parquet").write_bytes(b"old")
    proc = _fmlog_full(["dataset", smoke_dataset, "--out", tmp_path / "d.parquet"], tmp_path, 4096)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and "File too large" in err[0], proc.stderr
    assert md5s(tmp_path) == {"d.parquet": hashlib.md5(b"old").hexdigest()}


def test_salvage_out_refuses_an_existing_file_and_a_link(work, tmp_path, capsys):
    shutil.copytree(work / "A", tmp_path / "A")
    run = tmp_path / "A" / "run.mcap"
    run.write_bytes(run.read_bytes()[:-100])
    keep = tmp_path / "thesis.mcap"
    keep.write_bytes(b"my own file")
    (tmp_path / "link.mcap").symlink_to(keep)
    before = md5s(tmp_path)
    for out, fragment in ((keep, "exists"), (tmp_path / "link.mcap", "is a symbolic link")):
        assert main(["recordings", "salvage", str(run), "--out", str(out)]) == 2
        assert fragment in one_line(capsys)
    assert md5s(tmp_path) == before


def _children(pid: int) -> list[tuple[int, str]]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append((int(d.name), cmd))
    return out


def _wait_for_recording(parent: Path, name: str, size: int, proc) -> Path:
    deadline = time.time() + 600  # a loaded 2-core machine takes minutes to import and perceive
    while time.time() < deadline and proc.poll() is None:
        for stage in parent.glob(f".{name}.partial-*"):
            part = stage / ".run.mcap.part"
            if part.exists() and part.stat().st_size > size:
                return stage
        time.sleep(0.05)
    raise AssertionError(f"no recording grew in {parent}/.{name}.partial-*; the plan exited {proc.poll()}")


def test_a_second_writer_is_refused_and_a_killed_writer_keeps_its_files(work, tmp_path, capsys):
    """Two real planners on one --out: the second exits 2 naming the first's pid; then the first's
    recording writer process is killed alone: the planner exits 2 naming the folder its .part files are
    in, they are there, salvage recovers them, and the old run is byte-identical throughout."""
    shutil.copytree(work / "A", tmp_path / "A")
    before = md5s(tmp_path / "A")
    first = subprocess.Popen([sys.executable, "-m", "fmlog.cli", "plan", str(work / "p.json"),
                              "--num-seeds", "10", "--iters", "5000", "--out", str(tmp_path / "A")], env=ENV,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        stage = _wait_for_recording(tmp_path, "A", 100_000, first)
        capsys.readouterr()
        assert main(PLAN + [str(work / "p.json"), "--out", str(tmp_path / "A")]) == 2
        assert f"is being written by pid {first.pid}" in one_line(capsys)
        writers = [pid for pid, cmd in _children(first.pid) if "fmlog.record.writer_process mcap" in cmd]
        assert len(writers) == 1  # the MCAP's writer (the .rrd has its own, `writer_process.LANES`)
        os.kill(writers[0], signal.SIGKILL)
        err = first.communicate(timeout=120)[1].strip().splitlines()
    finally:
        first.kill()
    assert first.returncode == 2 and len(err) == 1, err
    assert f"the run's files are in {stage}" in err[0] and "is gone" in err[0], err
    assert (stage / ".run.mcap.part").stat().st_size > 100_000
    assert md5s(tmp_path / "A") == before
    assert main(["recordings", "salvage", str(stage)]) == 0
    from fmlog.record.repair import scan_file

    copy = scan_file(stage / "run.salvaged.mcap")
    assert copy.state == "complete" and copy.readable > 0


def test_generate_and_eval_refuse_a_folder_another_process_writes(smoke_dataset, tmp_path, capsys):
    """A child process holds the lock of folder D (as a running generate or eval does): both commands
    exit 2 naming its pid, and write nothing."""
    code = ("import sys, time; from fmlog.outputs import folder_lock\n"
            f"with folder_lock({str(tmp_path / 'D')!r}):\n    print('locked', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for argv in (["generate", "--env", "1", "--preset", "smoke", "--problems", "1", "--no-progress"],
                     ["eval", str(smoke_dataset), "--init", "linear", "--no-progress"]):
            capsys.readouterr()
            assert main(argv + ["--out", str(tmp_path / "D")]) == 2
            assert f"is being written by pid {holder.pid}" in one_line(capsys)
            assert not (tmp_path / "D").exists()
    finally:
        holder.kill()
        holder.wait()
