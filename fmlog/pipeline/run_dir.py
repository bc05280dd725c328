"""Layout of a planning run folder: problem.json, config.json, run.mcap, run.rrd."""

from __future__ import annotations

import json
from pathlib import Path

from fmlog.errors import RecordingError

PROBLEM_FILE = "problem.json"
CONFIG_FILE = "config.json"
RECORDING_NAME = "run"


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


def recording_path(run_dir: Path, suffix: str = ".mcap") -> Path:
    p = Path(run_dir) / f"{RECORDING_NAME}{suffix}"
    if not p.exists():
        part = p.with_name(f".{p.name}.part")
        hint = f" (an unfinished {part.name} exists: run `fmlog recordings salvage {part}`)" if part.exists() else ""
        raise RecordingError(f"{run_dir}: no {p.name}{hint}; expected the folder written by `fmlog plan --out`")
    return p
