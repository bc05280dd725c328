"""Bit-reproducible datasets: the same (env, seed, preset) gives bit-identical expert trajectories and
clouds whatever the worker count, the order or a kill and resume (smoke preset, real commands)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.expert import ExpertConfig, plan_expert
from fmlog.expert.validity import SphereValidity
from fmlog.batch.dataset import load_dataset
from fmlog.batch.generate import scan
from fmlog.robot import load_ur5e
from fmlog.scene import sample_problem

from pipeline_cli import ROOT, fmlog


def _by_problem(folder) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    ds = load_dataset(folder)
    return {str(p): (ds.trajectories_rad[i], ds.clouds[i]) for i, p in enumerate(ds.problem_id)}


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys() and a
    for pid in a:
        assert np.array_equal(a[pid][0], b[pid][0]), f"{pid}: trajectories differ"
        assert np.array_equal(a[pid][1], b[pid][1]), f"{pid}: clouds differ"


def test_expert_path_does_not_depend_on_what_the_process_planned_before():
    robot = load_ur5e()

    def plan(env, seed):
        p = sample_problem(env, seed, in_collision=configs_in_collision)
        v = SphereValidity(p.obstacles, margin_m=-0.015)
        return plan_expert(p.start_rad, p.goal_rad, robot.joint_limits, v, ExpertConfig(), seed=1000 * env + seed,
                           motion_valid=lambda a, b: v.motion_valid(a, b, 0.05)).path_rad

    first = plan(1, 300)
    plan(5, 300)
    plan(2, 302)
    again = plan(1, 300)
    assert len(first) >= 2 and np.array_equal(first, again)


def test_two_workers_give_the_one_worker_dataset_bit_for_bit(smoke_dataset, tmp_path):
    out = tmp_path / "w2"
    fmlog("generate", "--env", "1,7", "--preset", "smoke", "--problems", "2", "--workers", "2", "--out", out,
          "--no-progress")
    _assert_same(_by_problem(smoke_dataset), _by_problem(out))


def test_a_killed_and_resumed_run_gives_the_uninterrupted_dataset(smoke_dataset, tmp_path):
    out = tmp_path / "resumed"
    args = ["generate", "--env", "1,7", "--preset", "smoke", "--problems", "2", "--workers", "2", "--out", str(out),
            "--no-progress"]
    proc = subprocess.Popen([sys.executable, "-m", "fmlog.cli", *args], cwd=ROOT, start_new_session=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not scan(out) and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-run
    proc.wait()
    assert scan(out), "no problem finished before the kill"
    fmlog(*args)
    _assert_same(_by_problem(smoke_dataset), _by_problem(out))
