"""Which code made a run or a checkpoint: the git revision of the fmlog checkout.

Recorded with every run (`Recorder` metadata) and every checkpoint (`checkpoint.json`), always
under the key `git_revision`.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """`git rev-parse HEAD` of the fmlog checkout, or "unknown" (asked once per process: a subprocess costs ms)."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"
