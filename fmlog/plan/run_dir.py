"""Layout of a planning run folder (problem.json, config.json, run.mcap, run.rrd,
mesh.ply) and the checks
every command makes on its output path before it writes anything.

A plan writes its new run beside the folder it will replace (`.<name>.partial/`) and swaps it in
only when the run has finished (`staged_run_dir`): a typo, a bad device, a crash or a kill leaves
the previous run untouched. Readers of a folder pick its recordings by the rule of
`fmlog.record.files` (a salvaged copy stands in for its source).
"""

from __future__ import annotations

import contextlib
import json
import os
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


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(folder: Path, flag: str, shown: Path) -> None:
    probe = folder / f".fmlog-write-probe-{os.getpid()}-{uuid.uuid4().hex[:6]}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise ConfigError(f"{flag} {shown}: cannot write in {folder} ({err.strerror or err})") from None


def check_out_dir(path, flag: str = "--out") -> Path:
    """An output folder: absent (created later) or a folder; its nearest existing ancestor a writable folder."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{flag} {out}: is a file; give a folder (it is created if missing)")
    base = _nearest_existing(out)
    if not base.is_dir():
        raise ConfigError(f"{flag} {out}: {base} is a file, so no folder can be made under it")
    _probe_writable(base, flag, out)
    return out


def check_out_file(path, flag: str = "--out", suffixes: tuple[str, ...] = ()) -> Path:
    """An output file: not a folder, with an allowed suffix; its folder creatable and writable."""
    out = Path(path)
    if out.is_dir():
        raise ConfigError(f"{flag} {out}: is a folder; give a file name")
    if suffixes and out.suffix not in suffixes:
        raise ConfigError(f"{flag} {out}: must end in {' or '.join(suffixes)}")
    base = _nearest_existing(out.parent)
    if not base.is_dir():
        raise ConfigError(f"{flag} {out}: {base} is a file, so the output folder cannot be made")
    _probe_writable(base, flag, out)
    return out


def is_run_dir(path: Path) -> bool:
    """Does `path` look like a folder written by `fmlog plan` (or is it empty)?"""
    known = {PROBLEM_FILE, CONFIG_FILE}
    entries = [p.name for p in path.iterdir()]
    return not entries or any(n in known or n.startswith((RECORDING_NAME, f".{RECORDING_NAME}")) for n in entries)


def check_run_out(path, flag: str = "--out") -> Path:
    """A run folder to (re)place: absent, empty, or an earlier run folder; never any other folder."""
    out = check_out_dir(path, flag)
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
