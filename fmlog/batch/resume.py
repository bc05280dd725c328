"""What a batch run into an existing folder must agree with: resuming adds to the folder's shards,
so the rows of both runs must describe one experiment.

`check_resume` refuses an eval folder whose recordings came from another dataset (content hash) or
other checkpoints; `rrd_resume_note` says when a folder's shards were recorded with another --rrd
(a resume works either way); `used_checkpoints` is the provenance of the checkpoints an eval loads.
"""

from __future__ import annotations

import json
from pathlib import Path

from fmlog.errors import ConfigError


def used_checkpoints(inits, checkpoint_dir) -> dict:
    """{model kind: checkpoint_provenance} of the checkpoints the learned initializers `inits` load
    (the kind each loads is the registry's `InitializerSpec.checkpoint`)."""
    from fmlog.seed.checkpoint import checkpoint_provenance
    from fmlog.seed.factory import checkpoint_folder
    from fmlog.seed.registry import initializer_spec

    kinds = {initializer_spec(i).checkpoint for i in inits} - {None}
    return {k: checkpoint_provenance(checkpoint_folder(k, checkpoint_dir)) for k in sorted(kinds)}


def _pathless(v):
    """Checkpoint summaries without their folder path (the same checkpoint may be named from elsewhere)."""
    return {k: {kk: vv for kk, vv in s.items() if kk != "path"} for k, s in v.items()} if isinstance(v, dict) else v


def check_resume(out_dir, meta: dict) -> None:
    """ConfigError if `out_dir` already holds eval recordings made from another dataset (content
    hash) or other checkpoints: their rows would mix into one table."""
    from fmlog.record.read import command_metadata

    if not Path(out_dir).exists():
        return
    for path, old in command_metadata(out_dir, "eval"):
        for key in ("dataset_hash", "checkpoints"):
            if key in old and _pathless(old[key]) != _pathless(meta[key]):
                raise ConfigError(f"{path}: recorded {key} {json.dumps(old[key])[:200]} differs from this run's "
                                  f"{json.dumps(meta[key])[:200]}; evaluate into another --out")


def rrd_resume_note(out, command: str, rrd: str) -> str | None:
    """A line for stderr when `out` already holds `command` shards recorded with another --rrd: a resume
    works (the MCAP holds every problem whatever the choice; each shard's metadata says its own), but the
    folder's .rrd files then follow more than one rule."""
    from fmlog.record.read import command_metadata

    if not Path(out).exists():
        return None
    old = sorted({str(meta.get("rrd", "all")) for _, meta in command_metadata(out, command)} - {rrd})
    if not old:
        return None
    return (f"note: {out} holds shards recorded with --rrd {', '.join(old)}; the shards of this run use --rrd {rrd} "
            "(the MCAP holds every problem either way)")
