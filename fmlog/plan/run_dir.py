"""Layout of a planning run folder (fmlog-run.json, problem.json, config.json, run.mcap, run.rrd,
mesh.ply) and which folders a run may replace (`check_replaceable`; the commands' checks of their
output paths are `fmlog.cli.out_paths`).

A plan writes its new run beside the folder it will replace (`.<name>.partial-<pid>-<id>/`) and swaps
it in only when the run has finished (`staged_run_dir`), holding the folder's lock all along: a typo,
a bad device, a crash or a kill leaves the previous run untouched, and a second plan into the same
folder is refused while the first runs. Only a folder fmlog wrote (its marker, `fmlog.outputs`) or
an empty one is ever replaced. Readers of a folder pick its recordings by the rule of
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
from fmlog.outputs import (folder_lock, foreign_entries, hold_folder, owned_or_empty, release,
                           remove_stale, write_text)

PROBLEM_FILE = "problem.json"
CONFIG_FILE = "config.json"
RECORDING_NAME = "run"
PARTIAL_SUFFIX = ".partial"
MESH_FILE = "mesh.ply"  # the reconstructed obstacle surface (base frame [m]), beside the recordings


def write_json(path: Path, data: dict) -> None:
    """`data` as JSON at `path`, whole or not at all."""
    write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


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


RUN_KIND = "plan"  # the kind in a run folder's marker (`fmlog.outputs.MARKER_FILE`)
RUN_FILES = frozenset({PROBLEM_FILE, CONFIG_FILE, MESH_FILE, *(f"{RECORDING_NAME}{s}" for s in (".mcap", ".rrd")),
                       *(f".{RECORDING_NAME}{s}.part" for s in (".mcap", ".rrd")),
                       *(f"{RECORDING_NAME}.salvaged{s}" for s in (".mcap", ".rrd"))})  # what a run folder may hold


def check_replaceable(out: Path, flag: str = "--out") -> Path:
    """`out` if a run may be written there: absent, empty, or a folder `fmlog plan` wrote (its marker
    `fmlog-run.json` and nothing but `RUN_FILES`); any other folder is a one-line ConfigError."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{flag} {out}: is a file; give a folder (it is created if missing)")
    if out.is_dir():
        owned_or_empty(out, RUN_KIND, RUN_FILES, flag)
    return out


def _leftovers(out: Path) -> list[Path]:
    """Staging and replaced folders of earlier runs into `out` (`.<name>.partial-*`, `.<name>.old-*`)."""
    partial = f".{out.name}{PARTIAL_SUFFIX}"  # without a suffix: written before the lock
    prefixes = (f"{partial}-", f".{out.name}.old-")
    return [p for p in out.parent.iterdir() if (p.name == partial or p.name.startswith(prefixes)) and p.is_dir()]


def _recorded(stage: Path) -> bool:
    return any(p.name.endswith((".mcap.part", ".rrd.part", ".mcap", ".rrd")) for p in stage.iterdir())


@contextlib.contextmanager
def staged_run_dir(out: Path):
    """Yield a fresh folder beside `out`; on success it replaces `out` (rename, then the old one is
    deleted). Held from the first write to the swap: the lock of `out` (a second writer of `out` is
    refused, naming this one's pid) and the staging folder `.<name>.partial-<pid>-<id>/`.

    On an error or a kill `out` is untouched; the staging folder is removed, except when it holds a
    recording and the run was killed, crashed or lost its recording writer (a `RecordingError`, whose
    message then names the folder): kept for `fmlog recordings salvage` until the next run into `out`.
    The next run removes such leftovers only once no process holds them (a writer still finishing
    a killed planner's files holds its folder)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        if out.is_dir():
            owned_or_empty(out, RUN_KIND, RUN_FILES)  # again, now that no other fmlog writes it
        remove_stale(_leftovers(out))
        stage = out.with_name(f".{out.name}{PARTIAL_SUFFIX}-{os.getpid()}-{uuid.uuid4().hex[:6]}")
        stage.mkdir()
        held = hold_folder(stage)
        try:
            try:
                yield stage
            except RecordingError as err:
                if not _recorded(stage):
                    shutil.rmtree(stage, ignore_errors=True)
                    raise
                raise RecordingError(f"{err}; the run's files are in {stage}: `fmlog recordings salvage {stage}`") from None
            except FmlogError:
                shutil.rmtree(stage, ignore_errors=True)  # a bad input or an impossible plan: the error says it all
                raise
            except BaseException:
                if not _recorded(stage):
                    shutil.rmtree(stage, ignore_errors=True)  # nothing recorded yet: nothing to keep
                raise
            _swap(stage, out)
        finally:
            release(held)


def _swap(stage: Path, out: Path) -> None:
    """`stage` becomes `out`; the run it replaces is deleted (only if it is still nothing but a run)."""
    if out.is_dir() and foreign_entries(out, RUN_KIND, RUN_FILES) is not None:
        raise ConfigError(f"{out}: files that no run writes appeared in it while this run was planned; it was left "
                          f"as it is, and the new run is in {stage}")
    old = out.with_name(f".{out.name}.old-{uuid.uuid4().hex[:6]}")
    if out.exists():
        out.rename(old)
    stage.rename(out)
    if old.exists():
        shutil.rmtree(old, ignore_errors=True)
