"""`fmlog generate` (smoke preset) end to end, its resumability after SIGKILL, and `fmlog dataset`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import polars as pl
import pytest

from fmlog.batch.dataset import load_dataset
from fmlog.batch.generate import scan

from pipeline_cli import ROOT, fmlog


def test_smoke_dataset_has_kept_problems_with_six_clouds(smoke_dataset):
    ds = load_dataset(smoke_dataset)
    assert len(ds) == 4  # 2 kept per env, envs 1 and 7
    assert ds.trajectories_rad.shape == (4, 128, 6)
    assert ds.clouds.shape == (4, 6, 1024, 4)
    assert set(np.unique(ds.clouds[..., 3])) <= {0.0, 1.0}
    assert sorted(set(ds.split)) == ["train", "unseen", "val"]
    np.testing.assert_allclose(ds.trajectories_rad[:, 0], ds.start_rad, atol=1e-5)
    np.testing.assert_allclose(ds.trajectories_rad[:, -1], ds.goal_rad, atol=1e-2)


def test_parallel_read_equals_the_serial_one(smoke_dataset, monkeypatch):
    """Reader processes (used for large folders) give the same dataset, in the same order."""
    import fmlog.batch.dataset as dataset

    from fmlog.record.read import mcap_paths

    assert len(mcap_paths(smoke_dataset)) >= 2  # one shard per env: the pool has files to share
    serial = load_dataset(smoke_dataset)
    monkeypatch.setattr(dataset, "PARALLEL_MIN_BYTES", 0)
    parallel = load_dataset(smoke_dataset, workers=2)
    assert list(parallel.problem_id) == list(serial.problem_id) and list(parallel.split) == list(serial.split)
    assert np.array_equal(parallel.clouds, serial.clouds) and np.array_equal(parallel.trajectories_rad, serial.trajectories_rad)


def test_dataset_command_writes_one_row_per_problem_and_camera(smoke_dataset, tmp_path):
    out = tmp_path / "ds.parquet"
    proc = fmlog("dataset", smoke_dataset, "--out", out)
    assert json.loads(proc.stdout)["rows"] == 24
    df = pl.read_parquet(out)
    assert {"problem_id", "env", "seed", "split", "camera", "trajectory_rad", "cloud"} <= set(df.columns)
    assert df.schema["cloud"] == pl.Array(pl.Float32, (1024, 4))


def test_generate_killed_midway_resumes_without_loss_or_duplicates(tmp_path):
    out = tmp_path / "ds"
    args = [sys.executable, "-m", "fmlog.cli", "generate", "--env", "7", "--preset", "smoke", "--problems", "3",
            "--out", str(out), "--no-progress"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and not scan(out):
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-run
    proc.wait()
    before = scan(out)
    assert before, "no problem finished before the kill"
    fmlog("generate", "--env", "7", "--preset", "smoke", "--problems", "3", "--out", out, "--no-progress")
    after = scan(out)
    assert all(after[k] == v for k, v in before.items())  # nothing finished was lost or redone differently
    ds = load_dataset(out)
    assert len(ds) == 3 and len(set(ds.problem_id)) == 3


def test_reader_processes_hand_their_arrays_through_shared_memory_and_free_it(smoke_dataset, monkeypatch):
    """The parallel read's arrays come back in shared blocks, which are all freed; with no room in
    /dev/shm a reader stacks them as before."""
    from multiprocessing import shared_memory

    import fmlog.batch.dataset as dataset
    import fmlog.batch.shared_arrays as shared_arrays
    from fmlog.record.read import mcap_paths

    names = []
    views = shared_arrays.SharedArrays.views
    monkeypatch.setattr(shared_arrays.SharedArrays, "views", lambda self: (names.append(self.name), views(self))[1])
    monkeypatch.setattr(dataset, "PARALLEL_MIN_BYTES", 0)
    parallel = load_dataset(smoke_dataset, workers=2)
    assert len(names) == len(mcap_paths(smoke_dataset)) and len(parallel) == 4
    for name in names:
        with pytest.raises(FileNotFoundError):
            shared_memory.SharedMemory(name=name)
    monkeypatch.setattr(shared_arrays, "_room_for", lambda size: False)
    rows = dataset._read_file(mcap_paths(smoke_dataset)[0], share=True)
    assert rows.shared is None and rows.arrays["clouds"].shape[1:] == (6, 1024, 4)
