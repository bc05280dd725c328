"""Shared smoke artefacts for the pipeline tests: a tiny dataset and tiny checkpoints, built once
per session by the real commands (as subprocesses, like a user would run them)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fmlog.cli import main

from pipeline_cli import fmlog  # noqa: E402

PLAN = ["plan", "--num-seeds", "2", "--iters", "2"]


@pytest.fixture(scope="session")
def smoke_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke") / "dataset"
    fmlog("generate", "--env", "1,7", "--preset", "smoke", "--problems", "2", "--out", out, "--no-progress")
    return out


@pytest.fixture(scope="session")
def smoke_checkpoints(smoke_dataset, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ckpt")
    for model in ("fm", "transformer"):
        fmlog("train", smoke_dataset, "--model", model, "--preset", "tiny", "--epochs", "2",
              "--out", root / model, "--no-progress")
    return root


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    """The bad-input tables' folder: p.json, one finished run A (2 seeds, 2 iterations), damaged inputs."""
    w = tmp_path_factory.mktemp("bad")
    assert main(["scene", "--env", "1", "--seed", "0", "--out", str(w / "p.json")]) == 0
    assert main(PLAN + [str(w / "p.json"), "--out", str(w / "A")]) == 0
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
    _issue_24_inputs(w, p)
    return w


def _issue_24_inputs(w: Path, p: dict) -> None:
    """Issue 24's hostile inputs: unbounded files, JSON edge cases, damaged checkpoints, links, foreign folders."""
    import os
    import shutil

    text = (w / "p.json").read_text()
    (w / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (w / "bigint.json").write_text(text.replace('"seed": 0', '"seed": ' + "9" * 5000, 1))
    x0 = repr(p["obstacles"][0]["position_m"][0])
    (w / "e400.json").write_text(text.replace(x0, "1" + "0" * 400, 1))
    (w / "dup.json").write_text(text.rstrip().rstrip("}") + ', "env": 1\n}\n')
    named = json.loads(text)
    named["obstacles"][0]["name"] = "\ud800"
    (w / "surrogate.json").write_text(json.dumps(named))
    named = json.loads(text)
    named["obstacles"][0]["x" * 10_000_000] = 1
    (w / "bigname.json").write_text(json.dumps(named))
    (w / "empty.npy").write_bytes(b"")
    header = np.lib.format.header_data_from_array_1_0(np.zeros((1, 6)))
    with open(w / "claim.npy", "wb") as f:
        np.lib.format.write_array_header_1_0(f, {**header, "shape": (100_000_000_000, 6)})  # 6e11 elements, no data
    os.mkfifo(w / "fifo")
    shipped = Path(__file__).resolve().parents[2] / "fmlog" / "seed" / "checkpoints" / "fm" / "checkpoint.json"
    meta = json.loads(shipped.read_text())
    for name, change in (("big", lambda m: m["model_config"].update(latent_dim=400_000)), ("list", None),
                         ("norm5", lambda m: m["normalizer"].update(mean_rad=m["normalizer"]["mean_rad"][:5],
                                                                   std_rad=m["normalizer"]["std_rad"][:5]))):
        (w / f"ck_{name}" / "fm").mkdir(parents=True)
        m = json.loads(json.dumps(meta))
        if change is not None:
            change(m)
            m.pop("target_normalizer", None)
        (w / f"ck_{name}" / "fm" / "checkpoint.json").write_text(json.dumps(m) if change else "[]")
    for name, config in (("junk", "junk"), ("badtype", '{"init": 5, "num_seeds": "ten"}')):
        shutil.copytree(w / "A", w / f"cfg_{name}")
        (w / f"cfg_{name}" / "config.json").write_text(config)
    (w / "L").symlink_to(w / "A")
    (w / "loop1").symlink_to(w / "loop2")
    (w / "loop2").symlink_to(w / "loop1")
    for name, files in (("foreign", {"run.sh": "a", "notes.txt": "n", "data/big.csv": "d"}),
                        ("project", {"config.json": "{}", "src/main.py": "print()"}),
                        ("shipto/fm", {"mine.txt": "m"})):
        for rel, content in files.items():
            (w / name / rel).parent.mkdir(parents=True, exist_ok=True)
            (w / name / rel).write_text(content)
