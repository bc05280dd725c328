"""Issue 18's and issue 24's table: every case of "Why" (and the same kinds of input on the other
commands) run as a user would, with its exit code and the last line it printed (for a refusal: its
one stderr line). Markdown on stdout. Issue 24's rows are `tests/pipeline/test_bad_input.py`'s
CASES (the same argv, on the same inputs, made by its conftest), then the data-loss cases: md5s of
what must survive, two planners on one folder, a killed recording writer, a full disk.

    python scripts/bad_input_table.py WORKDIR      (WORKDIR is created; about three minutes on 2 cores)
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np

W = Path(sys.argv[1]).absolute()
ROOT = Path(__file__).resolve().parents[1]
FMLOG = [sys.executable, "-m", "fmlog.cli"]
ROWS: list[tuple[str, str, int, str]] = []


def sh(args: list[str], cwd: Path | None = None, preexec=None) -> tuple[int, str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run(FMLOG + args, capture_output=True, text=True, cwd=cwd or W, env=env, timeout=900,
                         preexec_fn=preexec)
    lines = [ln for ln in (out.stderr + out.stdout).strip().splitlines() if ln.strip()]
    err = [ln for ln in out.stderr.strip().splitlines() if ln.strip()]
    if args[:2] in (["recordings", "verify"], ["recordings", "salvage"]) and out.returncode != 2:
        return out.returncode, " / ".join(ln for ln in out.stdout.strip().splitlines() if not ln.startswith("file "))
    return out.returncode, (err[-1] if err and out.returncode else (lines[-1] if lines else ""))


def case(defect: str, args: list[str], expect: int | tuple, cwd: Path | None = None, preexec=None) -> int:
    rc, line = sh(args, cwd, preexec)
    ok = rc in (expect if isinstance(expect, tuple) else (expect,))
    ROWS.append((defect, "fmlog " + " ".join(shlex.quote(a) for a in args), rc, ("" if ok else "UNEXPECTED ") + line))
    return rc


def md5(p: Path) -> str:
    return hashlib.md5(p.read_bytes()).hexdigest()[:10]


def main() -> None:
    W.mkdir(parents=True, exist_ok=True)
    plan = ["plan", "--problem", "p.json", "--seeds", "2", "--iters", "2"]
    case("setup", ["scene", "--env", "1", "--seed", "0", "--out", "p.json"], 0)
    case("setup", plan + ["--out", "A"], 0)
    before = md5(W / "A/run.mcap")
    for bad in (["--init", "bogus"], ["--device", "cuda"], ["--device", "gpu"], ["--init", "fm-2", "--checkpoints", "nowhere"]):
        case("1 typo keeps the run", plan[:1] + plan[1:] + bad + ["--out", "A"], 2)
    same = md5(W / "A/run.mcap") == before
    ROWS.append(("1 typo keeps the run", "md5 of A/run.mcap before/after the four typos", 0 if same else 1,
                 f"{before} -> {md5(W / 'A/run.mcap')} ({'unchanged' if same else 'CHANGED'})"))
    case("1 typo keeps the run", ["recordings", "verify", "A"], 0)
    case("1 typo keeps the run", ["replay", "A"], 0)
    damaged_cases()
    bad_inputs()
    issue_24()
    print("| defect | command | exit | last line printed |\n|---|---|---|---|")
    for d, c, rc, line in ROWS:
        print(f"| {d} | `{c}` | {rc} | {line.replace('|', '/')[:300]} |")


def damaged_cases() -> None:
    import shutil

    for name in ("Z", "C", "K", "G", "R"):
        shutil.copytree(W / "A", W / name, dirs_exist_ok=True)
    z = bytearray((W / "Z/run.mcap").read_bytes())
    at = min(384 * 1024, len(z) // 2)
    z[at: at + 1024] = bytes(1024)  # dd if=/dev/zero bs=1024 count=1 seek=384 conv=notrunc
    (W / "Z/run.mcap").write_bytes(bytes(z))
    case("2 verify decodes", ["recordings", "verify", "Z/run.mcap"], 4)
    code = ("import warnings; warnings.simplefilter('ignore'); from fmlog.record import read_metrics; "
            "print(len(read_metrics('Z')), 'metrics rows read')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=W)
    ROWS.append(("2 verify decodes", "read_metrics('Z') on the zeroed file", out.returncode,
                 (out.stdout + out.stderr).strip().splitlines()[-1]))
    c = (W / "C/run.mcap").read_bytes()
    (W / "C/run.mcap").write_bytes(c[: len(c) // 10])
    case("3 exit codes / 7 lost count", ["recordings", "verify", "C/run.mcap"], 3)
    (W / "K/run.mcap").rename(W / "K/.run.mcap.part")
    case("3 exit codes", ["recordings", "verify", "K"], 3)
    (W / "R/run.rrd").write_bytes((W / "R/run.rrd").read_bytes()[:100])
    case("4 100-byte run.rrd", ["recordings", "verify", "R/run.rrd"], 3)
    case("5 salvage keeps later chunks", ["recordings", "salvage", "Z/run.mcap"], 0)
    code = ("import warnings; from fmlog.record import read_arrays; "
            "print([t for t in ('/plan/inputs', '/check/verdict', '/optimize/result') if read_arrays('Z', t)])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=W)
    ROWS.append(("5 salvage keeps later chunks", "topics read from Z after salvage", out.returncode,
                 (out.stdout + out.stderr).strip().splitlines()[-1]))
    case("5 salvage keeps later chunks", ["replay", "Z"], 0)
    g = W / "G/run.mcap"
    g.write_bytes(b"\x89MCAP0\r\n" + bytes(200))
    case("6 salvage of nothing", ["recordings", "salvage", "G/run.mcap"], 4)
    case("7 lost count", ["recordings", "salvage", "C/run.mcap"], 0)
    (W / "K/.run.mcap.part").rename(W / "K/run.mcap")
    kill_and_replan()


def kill_and_replan() -> None:
    """8: a killed plan, salvaged, then a new plan into the same folder: one run's rows, no leftovers."""
    import signal
    import time

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(FMLOG + ["plan", "--problem", "p.json", "--seeds", "10", "--iters", "200", "--out", "L"],
                            cwd=W, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stage = None
    for _ in range(600):
        stage = next(iter(W.glob(".L.partial-*")), None)
        part = [q for q in ((stage or W) / ".run.mcap.part", W / "L" / ".run.mcap.part") if q.exists()]
        if part and part[0].stat().st_size > 200_000:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    where = stage if stage and stage.exists() else W / "L"
    ROWS.append(("8 leftovers", "plan --out L killed with SIGKILL mid-run", proc.returncode,
                 f"L has {sorted(p.name for p in (W / 'L').iterdir()) if (W / 'L').exists() else 'nothing'}; "
                 f"left {sorted(p.name for p in where.iterdir())} in {where.name}"))
    from fmlog.outputs import in_use

    for _ in range(200):  # its writer process finishes the files, then lets go of the folder
        if not in_use(where):
            break
        time.sleep(0.05)
    case("8 leftovers", ["recordings", "salvage", where.name], 0)
    case("8 leftovers", ["plan", "--problem", "p.json", "--seeds", "2", "--iters", "2", "--out", "L"], 0)
    code = ("from fmlog.record import read_metrics; m = read_metrics('L'); "
            "print(m['run'].n_unique(), 'run(s),', len(m), 'rows; files:', sorted(p.name for p in __import__('pathlib').Path('L').iterdir()), "
            "'; leftovers:', sorted(p.name for p in __import__('pathlib').Path('.').iterdir() if p.name.startswith('.L.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=W)
    ROWS.append(("8 leftovers", "read_metrics('L') after the re-plan", out.returncode,
                 (out.stdout + out.stderr).strip().splitlines()[-1]))


def bad_inputs() -> None:
    p = json.loads((W / "p.json").read_text())
    (W / "utf8.json").write_bytes((W / "p.json").read_bytes().replace(b'"table"', b'"t\xffble"', 1))
    np.savez(W / "t.npz", q=np.zeros((128, 6)))
    (W / "t.npz").rename(W / "npz.npy")
    np.save(W / "complex.npy", np.zeros((128, 6), complex))
    np.save(W / "ok.npy", np.zeros((128, 6)))
    big = dict(p, obstacles=p["obstacles"] + [dict(p["obstacles"][0], name="huge", size_m=[1e300, 1e300, 1e300])])
    (W / "huge.json").write_text(json.dumps(big))
    far = dict(p, obstacles=p["obstacles"] + [dict(p["obstacles"][0], name="far", position_m=[1e6, 0, 0])])
    (W / "far.json").write_text(json.dumps(far))
    many = dict(p, obstacles=[dict(p["obstacles"][0], name=f"o{i}", position_m=[5.0 + i * 1e-3, 5, 5])
                              for i in range(100_000)])
    (W / "many.json").write_text(json.dumps(many))
    (W / "afile").write_text("x")
    plan = ["plan", "--seeds", "2", "--iters", "2", "--problem", "p.json"]
    for args in (plan[:-1] + ["utf8.json", "--out", "B"], ["check", "p.json", "npz.npy"],
                 plan + ["--seed", "-1", "--out", "B"], plan + ["--seeds", "1000000000", "--out", "B"],
                 plan + ["--out", "afile"], plan + ["--out", "/proc/fmlog-run"], plan + ["--out", "afile/run"],
                 ["check", "p.json", "complex.npy"], ["check", "huge.json", "ok.npy"], ["check", "far.json", "ok.npy"],
                 ["check", "many.json", "ok.npy"], plan[:-1] + ["many.json", "--out", "B"]):
        case("9-11 one line, exit 2", args, 2)
    for args in (["scene", "--env", "1", "--seed", "-1", "--out", "q.json"], ["scene", "--env", "9", "--seed", "0", "--out", "q.json"],
                 ["scene", "--env", "1", "--seed", "0", "--out", "afile/q.json"],
                 ["generate", "--env", "1", "--preset", "smoke", "--out", "afile"],
                 ["generate", "--env", "1", "--preset", "smoke", "--problems", "1000000000", "--out", "D"],
                 ["generate", "--env", "1", "--preset", "bogus", "--out", "D"],
                 ["generate", "--env", "1", "--preset", "smoke", "--workers", "100000", "--out", "D"],
                 ["generate", "--env", "1", "--preset", "smoke", "--seed", "-1", "--out", "D"],
                 ["dataset", "nowhere", "--out", "d.parquet"], ["dataset", "A", "--out", "afile/d.parquet"],
                 ["dataset", "A", "--out", "A"],
                 ["train", "--data", "nowhere", "--model", "fm", "--preset", "tiny", "--out", "T"],
                 ["train", "--data", "A", "--model", "fm", "--preset", "tiny", "--out", "afile"],
                 ["train", "--data", "A", "--model", "fm", "--preset", "tiny", "--epochs", "0", "--out", "T"],
                 ["train", "--data", "A", "--model", "fm", "--preset", "tiny", "--device", "cuda", "--out", "T"],
                 ["train", "--data", "A", "--model", "fm", "--preset", "bogus", "--out", "T"],
                 ["eval", "--data", "nowhere", "--out", "E"], ["eval", "--data", "A", "--inits", "bogus", "--out", "E"],
                 ["eval", "--data", "A", "--seeds", "1000000000", "--out", "E"], ["eval", "--data", "A", "--out", "afile"],
                 ["eval", "--data", "A", "--iters", "0,5,1000000000", "--out", "E"],
                 ["eval", "--data", "A", "--inits", "fm-2", "--checkpoints", "nowhere", "--out", "E"],
                 ["tables", "nowhere"], ["tables", "A", "--out", "afile"], ["tables", "afile"],
                 ["replay", "nowhere"], ["replay", "afile"], ["recordings", "verify", "nowhere"],
                 ["recordings", "salvage", "nowhere"], ["recordings", "verify", "B"],
                 ["demo", "--inits", "bogus", "--out", "M"], ["demo", "--seeds", "0", "--out", "M"],
                 ["demo", "--out", "afile"]):
        case("4 same inputs, other commands", args, 2)



def md5s(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()[:10] for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def survived(defect: str, what: str, folder: Path, before: dict) -> None:
    after = md5s(folder)
    ROWS.append((defect, f"md5 of every file under {folder.name}/ {what}", 0 if after == before else 1,
                 f"{len(before)} files, {'all unchanged' if after == before else 'CHANGED: ' + str(sorted(set(before.items()) ^ set(after.items())))[:200]}"))


def full_disk(limit_bytes: int):
    """preexec_fn: files may not grow past `limit_bytes` (EFBIG, what a full disk does to a write)."""
    import resource
    import signal

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return limit


def issue_24() -> None:
    """Issue 24: the test's table rows, then the data-loss cases as a user would meet them."""
    import shutil

    sys.path[:0] = [str(ROOT / "tests" / "pipeline")]
    from conftest import _issue_24_inputs
    from test_bad_input import CASES

    w = W / "i24"
    w.mkdir(exist_ok=True)
    for name in ("p.json", "ok.npy", "afile"):
        shutil.copy(W / name, w / name)
    shutil.copytree(W / "A", w / "A", dirs_exist_ok=True, symlinks=True)
    _issue_24_inputs(w, json.loads((w / "p.json").read_text()))
    for defect, argv, _ in CASES:
        if defect.startswith("24 "):
            case(defect, [a.replace("{w}", "i24") for a in argv], 2)
    plan = ["plan", "--problem", "i24/p.json", "--seeds", "2", "--iters", "2"]
    for name in ("foreign", "project"):
        before = md5s(w / name)
        case("24 ownership", plan + ["--out", f"i24/{name}"], 2)
        survived("24 ownership", f"after plan --out i24/{name}", w / name, before)
    case("24 --out . inside a run folder", ["plan", "--problem", "../p.json", "--seeds", "2", "--iters", "2",
                                            "--out", "."], 0, cwd=w / "A")
    old = w / "existing.json"
    shutil.copy(w / "p.json", old)
    before = md5s(w)
    case("24 scene on a full disk", ["scene", "--env", "3", "--seed", "5", "--out", "i24/existing.json"], 2,
         preexec=full_disk(1000))
    survived("24 scene on a full disk", "after it", w, before)
    case("24 dataset (setup)", ["generate", "--env", "1", "--preset", "smoke", "--problems", "1", "--no-progress",
                                "--out", "i24/D"], 0)
    (w / "d.parquet").write_bytes(b"old")
    before = md5s(w)
    case("24 dataset on a full disk", ["dataset", "i24/D", "--out", "i24/d.parquet"], 2, preexec=full_disk(4096))
    survived("24 dataset on a full disk", "after it (no .part left)", w, before)
    shutil.copytree(w / "ck_list", w / "ck_prov", dirs_exist_ok=True)
    shutil.copytree(ROOT / "fmlog" / "seed" / "checkpoints" / "fm", w / "ck_prov" / "fm", dirs_exist_ok=True)
    (w / "ck_prov" / "fm" / "PROVENANCE.json").write_text("[1, 2, 3]")
    case("24 PROVENANCE.json = [1, 2, 3]", ["eval", "--data", "i24/D", "--inits", "fm-2", "--checkpoints",
                                           "i24/ck_prov", "--out", "i24/E"], 2)
    race_and_kill(w)


def race_and_kill(w: Path) -> None:
    """Two planners on one --out, then the first's recording writer process killed alone."""
    import signal
    import time

    before = md5s(w / "A")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    first = subprocess.Popen(FMLOG + ["plan", "--problem", "i24/p.json", "--seeds", "10", "--iters", "5000",
                                      "--out", "i24/A"], cwd=W, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    stage = None
    for _ in range(1200):
        stage = next((s for s in w.glob(".A.partial-*") if (s / ".run.mcap.part").exists()
                      and (s / ".run.mcap.part").stat().st_size > 100_000), None)
        if stage or first.poll() is not None:
            break
        time.sleep(0.1)
    case("24 two plans into one --out", ["plan", "--problem", "i24/p.json", "--seeds", "2", "--iters", "2",
                                          "--out", "i24/A"], 2)
    writers = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == first.pid and \
                    b"writer_process" in (d / "cmdline").read_bytes():
                writers.append(int(d.name))
        except OSError:
            pass
    for pid in writers:
        os.kill(pid, signal.SIGKILL)
    err = [ln for ln in first.communicate(timeout=300)[1].splitlines() if ln.strip()]
    ROWS.append(("24 killed writer", f"the first plan, its writer process (pid {writers}) killed with SIGKILL",
                 first.returncode, err[-1] if err else ""))
    ROWS.append(("24 killed writer", "what the staging folder holds", 0 if stage and stage.exists() else 1,
                 f"{stage.name}: {sorted(p.name for p in stage.iterdir())}" if stage and stage.exists() else "nothing"))
    if stage and stage.exists():
        case("24 killed writer", ["recordings", "salvage", str(stage.relative_to(W))], 0)
    survived("24 two plans into one --out", "(the finished run) after the race and the kill", w / "A", before)


if __name__ == "__main__":
    main()
