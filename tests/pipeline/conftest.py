"""Shared smoke artefacts for the pipeline tests: a tiny dataset and tiny checkpoints, built once
per session by the real commands (as subprocesses, like a user would run them)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fmlog.cli import main

from pipeline_cli import fmlog  # noqa: E402

PLAN = ["plan", "--seeds", "2", "--iters", "2"]


@pytest.fixture(scope="session")
def smoke_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke") / "dataset"
    fmlog("generate", "--env", "1,7", "--preset", "smoke", "--problems", "2", "--out", out, "--no-progress")
    return out


@pytest.fixture(scope="session")
def smoke_checkpoints(smoke_dataset, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ckpt")
    for model in ("fm", "transformer"):
        fmlog("train", "--data", smoke_dataset, "--model", model, "--preset", "tiny", "--epochs", "2",
              "--out", root / model, "--no-progress")
    return root


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    """The bad-input tables' folder: p.json, one finished run A (2 seeds, 2 iterations), damaged inputs."""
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
