"""Shared smoke artefacts for the pipeline tests: a tiny dataset and tiny checkpoints, built once
per session by the real commands (as subprocesses, like a user would run them)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline_cli import fmlog  # noqa: E402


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
