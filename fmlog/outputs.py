"""What fmlog may write over, and how: the marker of a folder fmlog wrote, one writer per output
folder, files that appear whole or not at all, and output paths checked before any work.

Every command's output passes through here (`fmlog.plan.run_dir` builds the run-folder rules on
it):

- **Marker.** A run folder carries `fmlog-run.json` ({"format_version", "kind", "run", "pid",
  "created"}), written first. A command replaces a folder only if it is empty or carries the marker
  and holds nothing but the files its kind writes (`owned_or_empty`).
- **Lock.** `folder_lock(out)` holds an exclusive `fcntl.flock` on `.<name>.lock` beside `out` from
  the first write to the last (a run's swap): a second writer of the same folder gets a one-line
  `ConfigError` "<out> is being written by pid N". The lock file is removed while still held, and a
  writer that locked a file just removed retries, so no two ever hold one folder.
- **Staging folders in use.** A folder a process is still writing into (a plan's `.A.partial-*`,
  held by the planner and by the writer process until its files are closed) is share-locked
  (`hold_folder`); `in_use(folder)` is true while any such hold is alive, so a cleanup never removes
  what a live process writes.
- **Whole files.** `replacing(path)` yields a temporary name beside `path` and renames it into place
  only when the block finished; on any error (a full disk included) the temporary file is removed and
  `path` is as it was.
- **Paths.** `checked_out_path` refuses an output whose last component is a symbolic link, and one
  whose folders cannot be resolved (a symlink loop), before anything is read or computed.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import time
import uuid
from pathlib import Path

from fmlog.errors import ConfigError

MARKER_FILE = "fmlog-run.json"
MARKER_VERSION = 1
LOCK_SUFFIX = ".lock"


def shown(value, limit: int = 200) -> str:
    """`value` as text for an error message: at most `limit` characters of it, then how long it was."""
    text = str(value)
    text = text.encode("utf-8", "backslashreplace").decode("utf-8")  # lone surrogates print as \udxxx
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text):,} characters)"


# ---- paths ------------------------------------------------------------------------------------------

def checked_out_path(path, flag: str = "--out") -> Path:
    """`path` as given (".", "..": made absolute), checked: its last component is not a symbolic link
    and its folders resolve (no loop). ConfigError naming `flag` otherwise."""
    out = Path(path)
    if out.name in ("", ".", ".."):
        out = Path(os.path.abspath(out))
        if out.name == "":
            raise ConfigError(f"{flag} {shown(path)}: is the file-system root; give a folder under it")
    if out.is_symlink():
        try:
            target = os.readlink(out)
        except OSError:
            target = "?"
        raise ConfigError(f"{flag} {shown(path)}: is a symbolic link (to {shown(target)}); give the real path, "
                          f"fmlog does not write through links")
    try:
        out.parent.resolve(strict=False)
    except (RuntimeError, OSError) as err:  # RuntimeError: a symlink loop (Python < 3.13)
        raise ConfigError(f"{flag} {shown(path)}: its folder cannot be resolved ({shown(err)})") from None
    return out


# ---- the marker -------------------------------------------------------------------------------------

def write_marker(folder: Path, kind: str, run: str) -> dict:
    """Write `folder/fmlog-run.json` (whole or not at all) saying fmlog's `kind` writer made it."""
    marker = {"format_version": MARKER_VERSION, "kind": kind, "run": run, "pid": os.getpid(),
              "created": _dt.datetime.now(_dt.timezone.utc).isoformat()}
    write_text(Path(folder) / MARKER_FILE, json.dumps(marker, indent=2, sort_keys=True) + "\n")
    return marker


def read_marker(folder: Path) -> dict | None:
    """The folder's marker, or None when it has none (or a file by that name that fmlog did not write)."""
    path = Path(folder) / MARKER_FILE
    try:
        if not path.is_file() or path.is_symlink() or path.stat().st_size > 65_536:
            return None
        marker = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(marker, dict) or marker.get("format_version") != MARKER_VERSION or "kind" not in marker:
        return None
    return marker


def foreign_entries(folder: Path, kind: str, own: frozenset[str]) -> list[str] | None:
    """None if `folder` is empty or fmlog's `kind` folder holding only `own` names (and the marker);
    else the names that make it someone else's (["<no fmlog-run.json>"] first when the marker is missing)."""
    names = sorted(p.name for p in Path(folder).iterdir())
    if not names:
        return None
    marker = read_marker(folder)
    other = [n for n in names if n != MARKER_FILE and n not in own]
    if marker is not None and marker.get("kind") == kind and not other:
        return None
    return (["<no fmlog-run.json>"] if marker is None or marker.get("kind") != kind else []) + other


def owned_or_empty(folder, kind: str, own: frozenset[str], flag: str = "--out") -> None:
    """ConfigError (one line, naming the folder) unless `folder` may be replaced by a `kind` writer."""
    folder = Path(folder)
    bad = foreign_entries(folder, kind, own)
    if bad is None:
        return
    why = ("has no fmlog-run.json, so fmlog did not write it" if bad[0] == "<no fmlog-run.json>"
           else "carries another kind of fmlog folder's marker")
    files = [n for n in bad if n != "<no fmlog-run.json>"]
    listed = (f"; it holds {shown(', '.join(files[:5]), 120)}{' ...' if len(files) > 5 else ''}" if files else "")
    raise ConfigError(f"{flag} {shown(folder)}: exists and is not an fmlog {kind} folder ({why}{listed}); "
                      f"fmlog replaces only an empty folder or one it wrote; give a new folder, e.g. "
                      f"{shown(folder / 'run1')}")


# ---- locks ------------------------------------------------------------------------------------------

def lock_path(out: Path) -> Path:
    out = Path(out)
    return out.with_name(f".{out.name}{LOCK_SUFFIX}")


def _holder(fd: int) -> str:
    for _ in range(20):  # the holder writes its pid just after it locked
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        if text:
            return text
        time.sleep(0.01)
    return "?"


@contextlib.contextmanager
def folder_lock(out, flag: str = "--out"):
    """Hold the one-writer lock of folder `out` (see the module docstring) for the block."""
    import fcntl

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    path = lock_path(out)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _holder(fd)
            os.close(fd)
            raise ConfigError(f"{flag} {shown(out)}: {shown(out)} is being written by pid {pid} (lock {path.name}); "
                              f"wait for it to finish or give another {flag}") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # locked a lock file its last holder had just removed: take the new one
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        os.close(fd)


def hold_folder(folder) -> int:
    """Share-lock `folder` (a staging folder this process writes into); returns the fd, for `release`."""
    import fcntl

    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, fcntl.LOCK_SH)
    return fd


def release(fd: int) -> None:
    os.close(fd)  # closing the only descriptor drops the flock


def in_use(folder) -> bool:
    """Does a live process hold `folder` (`hold_folder`)? False for a folder left by a dead one."""
    import fcntl

    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def remove_stale(folders) -> None:
    """Remove each folder no live process holds (a killed run's leftovers)."""
    for folder in folders:
        if Path(folder).is_dir() and not Path(folder).is_symlink() and not in_use(folder):
            shutil.rmtree(folder, ignore_errors=True)


# ---- whole files ------------------------------------------------------------------------------------

def temporary_name(path: Path, keep_suffix: bool = False) -> Path:
    """A name beside `path` no other process uses: `.<name>.<pid>-<random>.tmp` (keep_suffix: then
    `path`'s suffix again, for writers that pick the format by it)."""
    return path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp{path.suffix if keep_suffix else ''}")


@contextlib.contextmanager
def replacing(path, keep_suffix: bool = False):
    """Yield a temporary path beside `path`; when the block finishes it replaces `path` (one rename).
    On any error the temporary file (or folder) is removed and `path` is untouched."""
    path = Path(path)
    if path.is_symlink():
        raise ConfigError(f"{shown(path)}: is a symbolic link; fmlog does not write through links")
    tmp = temporary_name(path, keep_suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def write_bytes(path, data: bytes) -> Path:
    """Write `data` to `path` whole or not at all (`replacing`)."""
    with replacing(path) as tmp:
        with open(tmp, "xb") as f:
            f.write(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))
