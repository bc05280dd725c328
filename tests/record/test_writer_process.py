"""Recorder(writer="process"): the same files as the inline writer, nothing lost when the planner is
killed, and a clear error when the writer process dies or fails."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from fmlog.errors import RecordingError
from fmlog.record import Recorder, read_arrays, read_metrics
from fmlog.record import topics as tp
from fmlog.record import writer_process
from fmlog.record.repair import scan_file
from record_example import example_problem
from rrd_rows import rrd_rows

ROOT = Path(__file__).resolve().parents[2]


def _record(d: Path, writer: str, rrd: str = "all") -> tuple[Path, Path]:
    rng = np.random.default_rng(0)
    with Recorder(d, name="run", metadata={"config": {"a": 1}}, writer=writer, rrd=rrd) as rec:
        for p in ("p1", "p2"):
            with rec.set_problem(p):
                with rec.stage("scene"):
                    rec.scene(example_problem())
                with rec.stage("render"):
                    for i in range(2):
                        rec.camera(i, rng.random((48, 64), dtype=np.float32),
                                   rng.integers(0, 3, (48, 64)).astype(np.int32), np.eye(3), np.eye(4))
                    rec.points(tp.PERCEPTION_POINTS, rng.random((256, 3), dtype=np.float32), rng.integers(0, 2, 256))
                with rec.stage("optimize"):
                    for it in range(12):
                        rec.iterate(it, rng.random(4), {"smoothness": rng.random(4)},
                                    q_rad=rng.random((4, 8, 6)) if it % 4 == 0 else None)
                rec.arrays(tp.CHECK_VERDICT, {"ok": p == "p1"}, feasible=np.array([p == "p1"] * 4))
                rec.metrics("check", {"success": p == "p1"})
                rec.end_problem(failed=p == "p2")
    return d / "run.mcap", d / "run.rrd"


@pytest.mark.parametrize("rrd", ["all", "failures"])
def test_the_writer_process_writes_what_the_inline_writer_writes(tmp_path, rrd):
    inline = _record(tmp_path / "inline", "inline", rrd)
    process = _record(tmp_path / "process", "process", rrd)
    for a, b in zip(inline, process):
        assert scan_file(b).state == "complete" and scan_file(a).state == "complete"
    for topic in (tp.OPTIMIZE_ITERATE, tp.CHECK_VERDICT, tp.SCENE_PROBLEM):
        ia, pa = read_arrays([inline[0]], topic), read_arrays([process[0]], topic)
        assert len(ia) == len(pa) > 0
        for x, y in zip(ia, pa):
            assert x.problem_id == y.problem_id and x.attrs == y.attrs
            assert x.arrays.keys() == y.arrays.keys()
            assert all(np.array_equal(x.arrays[k], y.arrays[k]) for k in x.arrays)
    keys = ["stage", "problem_id", "success"]
    assert read_metrics([inline[0]]).select(keys).equals(read_metrics([process[0]]).select(keys))
    for entity in (tp.SCENE_PROBLEM, f"{tp.OPTIMIZE_ITERATE}/cost"):
        assert len(rrd_rows(inline[1], entity)) == len(rrd_rows(process[1], entity)) > 0
    # with "failures" only the failed problem (p2) reaches the .rrd, in both
    assert len(rrd_rows(process[1], tp.SCENE_PROBLEM)) == (2 if rrd == "all" else 1)


_KILLED = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from fmlog.record import Recorder
    rec = Recorder(sys.argv[1], name="run", writer="process")
    with rec.set_problem("p1"):
        with rec.stage("optimize"):
            for it in range(40):
                rec.iterate(it, np.full(3, float(it)), {"goal": np.zeros(3)})
        rec.metrics("check", {"success": True})
    from fmlog.record.writer_process import LANES, writer
    print(*(writer(lane).proc.pid for lane in LANES), flush=True)
    os.kill(os.getpid(), signal.SIGKILL)  # the planner dies without closing its recorder
""")


def test_a_killed_planner_loses_nothing_the_writer_received(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, "-c", _KILLED, str(tmp_path)], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == -signal.SIGKILL, run.stderr
    pids = [int(p) for p in run.stdout.split()]
    assert len(pids) == 2, run.stdout  # one writer per stream kind
    for pid in pids:
        for _ in range(600):  # each writer reads end-of-file, finishes its file and exits
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"writer process {pid} did not exit after its planner was killed")
    mcap, rrd = tmp_path / ".run.mcap.part", tmp_path / ".run.rrd.part"
    assert not (tmp_path / "run.mcap").exists(), "a killed run must not look finished"
    assert scan_file(mcap).state == "unfinished" and scan_file(rrd).state == "unfinished"
    iterates = read_arrays([mcap], tp.OPTIMIZE_ITERATE)
    assert [int(b.arrays["cost"][0]) for b in iterates] == list(range(40))
    assert len(rrd_rows(rrd, f"{tp.OPTIMIZE_ITERATE}/cost")) > 0


def test_a_dead_writer_is_a_recording_error_that_names_it(tmp_path):
    rec = Recorder(tmp_path, name="run", writer="process")
    proc = writer_process.writer().proc
    proc.kill()
    proc.wait(timeout=30)
    with pytest.raises(RecordingError, match="recording writer process .* is gone"):
        rec.iterate(0, np.zeros(2))
    with pytest.raises(RecordingError, match="writer process"):
        rec.close()
    again = Recorder(tmp_path / "next", name="run", writer="process")  # a new writer starts for the next run
    again.metrics("check", {"success": True})
    again.close()
    assert (tmp_path / "next" / "run.mcap").exists()


def test_an_error_in_the_writer_is_raised_at_close_naming_the_file(tmp_path):
    rec = Recorder(tmp_path, name="run", writer="process")
    rec.metrics("check", {"success": True})
    for _ in range(200):  # the writer creates the file when it gets to the recorder's first call
        if (tmp_path / ".run.mcap.part").exists():
            break
        time.sleep(0.05)
    (tmp_path / ".run.mcap.part").unlink()  # the file vanishes under the writer: its rename must fail
    with pytest.raises(RecordingError, match=r"run\.mcap failed in the writer process: FileNotFoundError"):
        rec.close()
    assert (tmp_path / "run.rrd").exists(), "the other file is still finished"


def test_a_bad_writer_choice_names_the_allowed_ones(tmp_path):
    with pytest.raises(RecordingError, match="Recorder.writer = 'thread': allowed inline, process"):
        Recorder(tmp_path, writer="thread")


def test_a_forked_child_starts_its_own_writer(tmp_path):
    """A child forked after the parent started its writer must not write into the parent's pipe."""
    parent = writer_process.writer()
    pid = os.fork()
    if pid == 0:  # the child: record one file, report through the exit code
        code = 1
        try:
            with Recorder(tmp_path / "child", name="run", writer="process") as rec:
                rec.metrics("check", {"success": True})
            code = 0 if writer_process.writer() is not parent and (tmp_path / "child" / "run.mcap").exists() else 3
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    with Recorder(tmp_path / "parent", name="run", writer="process") as rec:  # the parent's writer still works
        rec.metrics("check", {"success": True})
    assert writer_process.writer() is parent and (tmp_path / "parent" / "run.mcap").exists()


def test_a_process_writer_leaves_mcap_and_rerun_to_the_writer_process(tmp_path):
    """The streams travel as factories (`fmlog.record.streams`), not names, and still import mcap and
    rerun only where they run: a recorder with `writer="process"` records both files, and its own
    process never imported either library."""
    code = textwrap.dedent(f"""
        import sys, numpy as np
        from fmlog.record import Recorder
        with Recorder({str(tmp_path)!r}, name="a", writer="process") as rec:
            with rec.set_problem("p1"):
                rec.points("/perception/points", np.zeros((16, 3), np.float32), np.zeros(16, int))
                rec.metrics("check", {{"success": True}})
        print(sorted({{m.split(".")[0] for m in sys.modules}} & {{"mcap", "mcap_protobuf", "rerun", "rerun_bindings"}}))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
    assert scan_file(tmp_path / "a.mcap").state == "complete" and scan_file(tmp_path / "a.rrd").state == "complete"
    metrics = read_metrics(tmp_path)
    assert metrics.filter(metrics["stage"] == "check")["success"].to_list() == [True]


def test_deferred_iterations_keep_the_values_of_their_call(tmp_path):
    """The process writer's Rerun lane holds set_time/iterate calls until the next other call: the cost
    plot still shows each iteration's values as they were at its call, though the caller reuses its array."""
    cost = np.zeros(3)
    with Recorder(tmp_path, name="run", writer="process") as rec:
        with rec.stage("optimize"):
            for it in range(5):
                cost[:] = it  # one buffer, rewritten every iteration (as an optimizer's output tensor may be)
                rec.iterate(it, cost, {"goal": cost})
    rows = rrd_rows(tmp_path / "run.rrd", f"{tp.OPTIMIZE_ITERATE}/cost")
    by_iter = {r[tp.TIMELINE_OPT_ITER_LOCAL]: r["Scalars:scalars"] for r in rows if r.get("Scalars:scalars")}
    assert by_iter == {it: [float(it)] * 3 for it in range(5)}, by_iter
