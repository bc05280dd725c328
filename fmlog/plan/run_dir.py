"""Layout of a planning run folder (problem.json, config.json, run.mcap, run.rrd, mesh.ply) and
which folders a run may replace (`check_replaceable`; the commands' checks of their output paths
are `fmlog.cli.out_paths`).

A plan writes its new run beside the folder it will replace (`.<name>.partial/`) and swaps it in
only when the run has finished (`staged_run_dir`): a typo, a bad device, a crash or a kill leaves
the previous run untouched. Readers of a folder pick its recordings by the rule of
`fmlog.record.files` (a salvaged copy stands in for its source).
"""

from __future__ import annotations

import contextlib
import json
import shutil
import uuid
from pathlib import Path

from fmlog.errors import ConfigError, FmlogError, RecordingError

PROBLEM_FILE = "problem.json"
CONFIG_FILE = "config.json"
RECORDING_NAME = "run"
PARTIAL_SUFFIX = ".partial"
MESH_FILE = "mesh.ply"  # the reconstructed obstacle surface (base frame [m]), beside the recordings


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


def recording_path(run_dir: Path, suffix: str = ".mcap") -> Path:
    """The file readers use for the run's recording: `run<suffix>`, or its salvaged copy
    (`run.salvaged<suffix>`) when that is current, or the unfinished `.run<suffix>.part`."""
    from fmlog.record.files import choose

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RecordingError(f"{run_dir}: no such run folder; expected the folder written by `fmlog plan --out`")
    names = [f"{RECORDING_NAME}{suffix}", f".{RECORDING_NAME}{suffix}.part", f"{RECORDING_NAME}.salvaged{suffix}"]
    chosen = choose([run_dir / n for n in names if (run_dir / n).is_file()])
    if not chosen:
        raise RecordingError(f"{run_dir}: no {RECORDING_NAME}{suffix}; expected the folder written by `fmlog plan --out`")
    return chosen[0]


def is_run_dir(path: Path) -> bool:
    """Does `path` look like a folder written by `fmlog plan` (or is it empty)?"""
    known = {PROBLEM_FILE, CONFIG_FILE}
    entries = [p.name for p in path.iterdir()]
    return not entries or any(n in known or n.startswith((RECORDING_NAME, f".{RECORDING_NAME}")) for n in entries)


def check_replaceable(out: Path, flag: str = "--out") -> Path:
    """`out` if a run may be written there: absent, empty, or an earlier run folder; never any other folder."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{flag} {out}: is a file; give a folder (it is created if missing)")
    if out.is_dir() and not is_run_dir(out):
        raise ConfigError(f"{flag} {out}: exists and is not a run folder (no {PROBLEM_FILE} or {RECORDING_NAME}.*); "
                          f"give a new folder, e.g. {out / 'run1'}")
    return out


@contextlib.contextmanager
def staged_run_dir(out: Path):
    """Yield a fresh folder beside `out`; on success it replaces `out` (rename, then the old one is
    deleted). On an error or a kill `out` is untouched; the staging folder `.<name>.partial/` is
    removed, except after a crash or kill that left a recording in it (kept for `fmlog recordings
    salvage` until the next run into `out`)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = out.with_name(f".{out.name}{PARTIAL_SUFFIX}")
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir()
    try:
        yield stage
    except FmlogError:
        shutil.rmtree(stage, ignore_errors=True)  # a bad input or an impossible plan: the error says it all
        raise
    except BaseException:
        if not any(p.name.endswith((".mcap.part", ".rrd.part", ".mcap", ".rrd")) for p in stage.iterdir()):
            shutil.rmtree(stage, ignore_errors=True)  # nothing recorded yet: nothing to keep
        raise
    old = out.with_name(f".{out.name}.old-{uuid.uuid4().hex[:6]}")
    if out.exists():
        out.rename(old)
    stage.rename(out)
    if old.exists():
        shutil.rmtree(old, ignore_errors=True)
