"""The flags `fmlog generate` and `fmlog eval` share: --backend/--address and --rrd."""

from __future__ import annotations


def add_rrd_argument(p, failures: str) -> None:
    """--rrd all|failures|none (shared by generate and eval; `failures` says what fails there)."""
    from fmlog.record.rrd_filter import RRD_CHOICES, RRD_HELP

    p.add_argument("--rrd", default="all", choices=RRD_CHOICES, help=f"{RRD_HELP}; {failures}")


def add_backend_arguments(p) -> None:
    """--backend local|ray and --address (shared by generate and eval; the rule that joins them is
    `fmlog.batch.shards.check_backend`)."""
    from fmlog.batch.shards import BACKENDS

    p.add_argument("--backend", default="local", choices=BACKENDS,
                   help="local worker processes or Ray actors")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join (host:6379, ray://host:10001 or auto); default: a local Ray instance "
                        "of --workers CPUs")
