"""`fmlog check`: exit 0 with a JSON verdict whatever the verdict; exit 2 and one line on bad input."""

import json
import subprocess
import sys

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.scene.io import save_problem
from fmlog.scene.sampler import sample_problem


def run(*args):
    return subprocess.run([sys.executable, "-m", "fmlog.cli", "check", *map(str, args)], capture_output=True, text=True, timeout=120)


def test_check_command_exit_codes(tmp_path):
    prob = sample_problem(1, 0, in_collision=configs_in_collision)
    pfile = save_problem(prob, tmp_path / "p.json")
    straight = tmp_path / "straight.npy"
    np.save(straight, np.linspace(prob.start_rad, prob.goal_rad, 128))
    still = tmp_path / "still.npy"
    np.save(still, np.repeat(prob.start_rad[None], 128, axis=0))

    r = run(pfile, straight)
    assert r.returncode == 0, r.stderr
    v = json.loads(r.stdout)
    assert v["collision_free"] is False and v["feasible"] is False and v["obstacle"]

    r = run(pfile, still, "--dt", "0.1")
    assert r.returncode == 0, r.stderr
    v = json.loads(r.stdout)
    assert v["collision_free"] is True and v["goal_reached"] is False

    bad_json = tmp_path / "bad.json"
    bad_json.write_text("{not json")
    bad_shape = tmp_path / "bad.npy"
    np.save(bad_shape, np.zeros((128, 5)))
    for args, needle in (
        ((tmp_path / "missing.json", straight), "no such file"),
        ((bad_json, straight), "malformed JSON"),
        ((pfile, bad_shape), "shape"),
    ):
        r = run(*args)
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("fmlog check: error:") and needle in lines[0], r.stderr
