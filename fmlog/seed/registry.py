"""The initializer registry: every initializer name, in the paper's order, and how it is built.

The one home of the list: `make_initializer` builds from it, and the CLI help, `fmlog eval` and
`fmlog.analyze` take their names (and the paper's labels) from it. Light on purpose (no torch):
`analyze` imports it without loading the networks.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from fmlog.errors import ConfigError


@dataclass(frozen=True)
class InitializerSpec:
    """How one initializer is built.

    checkpoint: the checkpoint kind it loads ("fm", "transformer") or None (no weights);
    num_steps: Euler steps of Flow Matching (None: a single regression pass or no network);
    replicate: S seeds per problem (False: S = 1 whatever num_seeds); paper_label: the paper's name.
    """

    name: str
    checkpoint: str | None
    num_steps: int | None
    replicate: bool
    paper_label: str


INITIALIZERS: dict[str, InitializerSpec] = {s.name: s for s in (
    InitializerSpec("linear", None, None, False, "Linear Interpolation"),
    InitializerSpec("linear-batch", None, None, True, "Linear Interpolation-batch"),
    InitializerSpec("transformer", "transformer", None, False, "Transformer"),
    InitializerSpec("transformer-batch", "transformer", None, True, "Transformer-batch"),
    InitializerSpec("fm-1", "fm", 1, True, "FM 1-step"),
    InitializerSpec("fm-2", "fm", 2, True, "FM 2-step"),
)}
INITIALIZER_NAMES: tuple[str, ...] = tuple(INITIALIZERS)  # the paper's six, in its order
_FM_K = re.compile(r"fm-(\d+)")
NAMES_HELP = ", ".join(INITIALIZER_NAMES) + ", fm-K (any K >= 1)"


def initializer_spec(name: str) -> InitializerSpec:
    """The spec called `name` (any `fm-K`, K >= 1, too); ConfigError listing the valid names."""
    if isinstance(name, str) and name in INITIALIZERS:
        return INITIALIZERS[name]
    match = _FM_K.fullmatch(name) if isinstance(name, str) else None
    if match and int(match.group(1)) >= 1:
        k = int(match.group(1))
        return InitializerSpec(name, "fm", k, True, f"FM {k}-step")
    raise ConfigError(f"unknown initializer {name!r}; valid: {NAMES_HELP}")


def paper_label(name: str) -> str:
    """The paper's method label of an initializer name (the name itself when it has none)."""
    try:
        return initializer_spec(name).paper_label
    except ConfigError:
        return name
