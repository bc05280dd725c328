"""Validate before you write: the checks every command makes on its inputs before it creates or
touches any output (names, devices, checkpoints, sizes, seeds; output paths are checked by
`fmlog.cli.out_paths`). Each raises `ConfigError` (or the stage's own error) naming the flag,
the bad value and what is allowed, which the CLI prints as one line with exit code 2.

The limits (`fmlog.plan.limits`, re-exported here) bound what one command may allocate.
"""

from __future__ import annotations

from pathlib import Path

from fmlog.errors import CheckpointError, ConfigError

from fmlog.plan.limits import (MAX_EPOCHS, MAX_ITERATIONS, MAX_PROBLEMS_PER_ENV, MAX_SEED,  # noqa: F401
                               MAX_SEEDS, MAX_WORKERS)


def check_int(value, flag: str, lo: int, hi: int) -> int:
    """An integer flag within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigError(f"{flag} {value}: allowed {lo:,}..{hi:,}")
    return value


def check_seed(value, flag: str = "--seed") -> int:
    return check_int(value, flag, 0, MAX_SEED)


def check_device(device: str, flag: str = "--device") -> str:
    """cpu, cuda, cuda:N (that device must exist here) or auto (`fmlog.device`, the one device rule)."""
    from fmlog.device import check_device as check

    return check(device, flag)


def check_checkpoint_dir(path, flag: str = "--checkpoints") -> str | None:
    if path is None:
        return None
    if not Path(path).is_dir():
        raise CheckpointError(f"{flag} {path}: no such folder (expected one holding fm/ and transformer/)")
    return str(path)


def check_initializers(names, checkpoint_dir, device: str, flag: str = "--init") -> None:
    """Every initializer can be built here: known name, checkpoint present and loadable, on `device`."""
    from fmlog.errors import FmlogError
    from fmlog.seed import make_initializer

    for name in names:
        try:
            make_initializer(name, checkpoint_dir=checkpoint_dir, device=device)
        except FmlogError as err:
            raise type(err)(f"{flag} {name}: {err}") from None
