"""Validate before you write: the checks every command makes on its inputs before it creates or
touches any output (names, devices, checkpoints, sizes, seeds; output paths are checked by
`fmlog.plan.run_dir`). Each raises `ConfigError` (or the stage's own error) naming the flag,
the bad value and what is allowed, which the CLI prints as one line with exit code 2.

The limits below bound what one command may allocate; they are far above every preset.
"""

from __future__ import annotations

from pathlib import Path

from fmlog.errors import CheckpointError, ConfigError

MAX_SEED = 2**32 - 1  # numpy SeedSequence / torch generators take any; recorded as JSON ints
MAX_SEEDS = 1_024  # seeds per problem (the paper uses 10; one seed is 128 x 6 waypoints)
MAX_ITERATIONS = 10_000  # optimizer iterations (the paper's largest budget is 100)
MAX_WORKERS = 64
MAX_PROBLEMS_PER_ENV = 100_000  # the paper's dataset has ~630 per env
MAX_EPOCHS = 100_000


def check_int(value, flag: str, lo: int, hi: int) -> int:
    """An integer flag within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigError(f"{flag} {value}: allowed {lo:,}..{hi:,}")
    return value


def check_seed(value, flag: str = "--seed") -> int:
    return check_int(value, flag, 0, MAX_SEED)


def check_device(device: str, flag: str = "--device") -> str:
    """cpu, cuda, cuda:N (that device must exist here) or auto."""
    import torch

    if device == "auto" or device == "cpu":
        return device
    if not isinstance(device, str) or not (device == "cuda" or device.startswith("cuda:")):
        raise ConfigError(f"{flag} {device!r}: allowed cpu, cuda, cuda:N or auto")
    index = device.partition(":")[2]
    if index and not index.isdigit():
        raise ConfigError(f"{flag} {device!r}: the device index must be a number (cuda:0)")
    if not torch.cuda.is_available():
        raise ConfigError(f"{flag} {device}: no CUDA device is available on this machine; use cpu or auto")
    if index and int(index) >= torch.cuda.device_count():
        raise ConfigError(f"{flag} {device}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return device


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
