"""The checks every command makes on its output path before it writes anything: a folder that can
be made and written (`check_out_dir`), a file with an allowed suffix in such a folder
(`check_out_file`), and a run folder that may be replaced (`check_run_out`: absent, empty or an
earlier run that fmlog marked as its own, by the rule of `fmlog.plan.run_dir.check_replaceable`). Each raises `ConfigError`
naming the flag, which the CLI prints as one line with exit code 2.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

from fmlog.errors import ConfigError
from fmlog.outputs import checked_out_path
from fmlog.plan.run_dir import check_replaceable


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
    out = checked_out_path(path, flag)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{flag} {out}: is a file; give a folder (it is created if missing)")
    base = _nearest_existing(out)
    if not base.is_dir():
        raise ConfigError(f"{flag} {out}: {base} is a file, so no folder can be made under it")
    _probe_writable(base, flag, out)
    return out


def check_out_file(path, flag: str = "--out", suffixes: tuple[str, ...] = ()) -> Path:
    """An output file: not a folder, with an allowed suffix; its folder creatable and writable."""
    out = checked_out_path(path, flag)
    if out.is_dir():
        raise ConfigError(f"{flag} {out}: is a folder; give a file name")
    if suffixes and out.suffix not in suffixes:
        raise ConfigError(f"{flag} {out}: must end in {' or '.join(suffixes)}")
    base = _nearest_existing(out.parent)
    if not base.is_dir():
        raise ConfigError(f"{flag} {out}: {base} is a file, so the output folder cannot be made")
    _probe_writable(base, flag, out)
    return out


def check_run_out(path, flag: str = "--out") -> Path:
    """A run folder to (re)place: absent, empty, or a folder `fmlog plan` wrote; never any other folder."""
    return check_replaceable(check_out_dir(path, flag), flag)
