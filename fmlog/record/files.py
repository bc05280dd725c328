"""Which recording files of a folder are read: the naming rule for unfinished and salvaged files.

A recording `X` is written as `.X.mcap.part` (`.X.rrd.part`) and renamed to `X.mcap` (`X.rrd`) when
closed. `fmlog recordings salvage` writes the repaired copy of `X.mcap` or `.X.mcap.part` as
`X.salvaged.mcap` (`X.salvaged.rrd`) beside it. Every reader (`read_*`, replay, dataset, eval,
tables, generate's resume) picks ONE file per recording, so nothing is counted twice:

1. a salvaged copy newer than its source stands in for the source (it holds every readable
   message of it);
2. a salvaged copy older than the file it was made from is stale (a later run wrote that name
   again): it is ignored, and `verify` says so;
3. otherwise the finished `X.mcap`, else the unfinished `.X.mcap.part`.

A new plan into a run folder removes every older file of its recording when it swaps in.
"""

from __future__ import annotations

import os
from pathlib import Path

from fmlog.errors import RecordingError

FORMATS = (".mcap", ".rrd")
SALVAGED = ".salvaged"


def split_name(path: Path) -> tuple[str, str, str] | None:
    """(recording name X, format suffix, kind in final | part | salvaged) of a recording file, else None."""
    name = path.name
    kind = "final"
    if name.endswith(".part") and name.startswith("."):
        name, kind = name[1: -len(".part")], "part"
    for suffix in FORMATS:
        if name.endswith(suffix):
            stem = name[: -len(suffix)]
            if kind == "final" and stem.endswith(SALVAGED):
                return stem[: -len(SALVAGED)], suffix, "salvaged"
            return stem, suffix, kind
    return None


def salvaged_path(path: Path) -> Path:
    """Where `salvage` writes the repaired copy of `path`: `X.salvaged.<fmt>` beside it."""
    parts = split_name(Path(path))
    if parts is None or parts[2] == "salvaged":
        raise RecordingError(f"{path}: not a recording to salvage (expected X.mcap, X.rrd or their .part files)")
    return Path(path).with_name(f"{parts[0]}{SALVAGED}{parts[1]}")


def sources_of(path: Path) -> list[Path]:
    """The files a salvaged copy may stand in for: `X.<fmt>` and `.X.<fmt>.part`."""
    stem, suffix, _ = split_name(Path(path))
    return [Path(path).with_name(f"{stem}{suffix}"), Path(path).with_name(f".{stem}{suffix}.part")]


def is_stale(salvaged: Path) -> bool:
    """A salvaged copy is stale when a source file of its name was written after it."""
    t = salvaged.stat().st_mtime_ns
    return any(s.exists() and s.stat().st_mtime_ns > t for s in sources_of(salvaged))


def choose(files: list[Path]) -> list[Path]:
    """One file per (folder, recording name, format), by the rule in the module docstring; sorted."""
    groups: dict[tuple, dict[str, Path]] = {}
    for p in files:
        parts = split_name(p)
        if parts is not None:
            groups.setdefault((str(p.parent), parts[0], parts[1]), {})[parts[2]] = p
    out = []
    for kinds in groups.values():
        salv = kinds.get("salvaged")
        if salv is not None and not is_stale(salv):
            out.append(salv)
        else:
            out.append(kinds.get("final") or kinds.get("part") or salv)
    return sorted(p for p in out if p is not None)


def recording_files(target, suffixes=FORMATS, every: bool = False) -> list[Path]:
    """Files of `target` (a file, a folder searched recursively, or a list of them) in sorted order.

    every=False applies the rule above (what readers read); every=True lists every file (verify)."""
    targets = [target] if isinstance(target, (str, os.PathLike)) else list(target)
    found: list[Path] = []
    for t in map(Path, targets):
        if t.is_dir():
            inside = [q for q in t.rglob("*") if q.is_file() and (s := split_name(q)) is not None and s[1] in suffixes]
            found += sorted(inside) if every else choose(inside)
        elif t.is_file():
            found.append(t)
        else:
            raise RecordingError(f"{t}: no such recording or folder (give {'/'.join(suffixes)} files or folders holding them)")
    return found
