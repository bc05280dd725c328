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
    select: `fm-K-selN` (beyond the paper): draw N seeds, and the planner hands the S best by the
    perceived field's collision + self-collision + limit cost to the optimizer (None: all drawn).
    guidance: `fm-K-gW`: classifier-free guidance weight on the cloud (1 = none; needs a network
    trained with cloud dropout); None (a name without -gW): the checkpoint's own default
    (`Checkpoint.sampling_guidance`, 1 unless it was shipped with `--ship-guidance`).
    """

    name: str
    checkpoint: str | None
    num_steps: int | None
    replicate: bool
    paper_label: str
    select: int | None = None
    guidance: float | None = None


INITIALIZERS: dict[str, InitializerSpec] = {s.name: s for s in (
    InitializerSpec("linear", None, None, False, "Linear Interpolation"),
    InitializerSpec("linear-batch", None, None, True, "Linear Interpolation-batch"),
    InitializerSpec("transformer", "transformer", None, False, "Transformer"),
    InitializerSpec("transformer-batch", "transformer", None, True, "Transformer-batch"),
    InitializerSpec("fm-1", "fm", 1, True, "FM 1-step"),
    InitializerSpec("fm-2", "fm", 2, True, "FM 2-step"),
)}
INITIALIZER_NAMES: tuple[str, ...] = tuple(INITIALIZERS)  # the paper's six, in its order
_FM_K = re.compile(r"fm-([0-9]+)(?:-sel([0-9]+))?(?:-g([0-9]{1,3}(?:\.[0-9]{1,6})?))?")  # ASCII digits
MAX_FM_STEPS, MAX_SELECT = 64, 1024
NAMES_HELP = (", ".join(INITIALIZER_NAMES) + f", fm-K (1 <= K <= {MAX_FM_STEPS}), fm-K-selN (draw N <= {MAX_SELECT}, "
              "keep the best by the perceived field), fm-K-gW (guidance weight W)")


def initializer_spec(name: str) -> InitializerSpec:
    """The spec called `name` (any `fm-K`, 1 <= K <= MAX_FM_STEPS, too); ConfigError listing the valid names."""
    if isinstance(name, str) and name in INITIALIZERS:
        return INITIALIZERS[name]
    match = _FM_K.fullmatch(name) if isinstance(name, str) else None
    if match and any(g is not None and len(g) > 6 for g in match.groups()):  # lengths first: a 5,000-digit K
        raise ConfigError(f"initializer {_short(name)}: fm-K takes K = 1..{MAX_FM_STEPS}, sel 1..{MAX_SELECT}")
    if match and 1 <= int(match.group(1)) <= MAX_FM_STEPS:
        k = int(match.group(1))
        sel = None if match.group(2) is None else int(match.group(2))
        w = None if match.group(3) is None else float(match.group(3))
        if sel is not None and not 1 <= sel <= MAX_SELECT:
            raise ConfigError(f"initializer {_short(name)}: sel{sel} draws {sel} seeds; allowed 1..{MAX_SELECT}")
        if w is not None and not w <= 20.0:
            raise ConfigError(f"initializer {_short(name)}: guidance weight {w}; allowed 0..20")
        label = f"FM {k}-step" + (f" sel{sel}" if sel else "") + (f" g{match.group(3)}" if match.group(3) else "")
        return InitializerSpec(name, "fm", k, True, label, select=sel, guidance=w)
    raise ConfigError(f"unknown initializer {_short(name)}; valid: {NAMES_HELP}")


def _short(name) -> str:
    """repr of a name, at most ~60 characters (a bad value is quoted, not echoed whole)."""
    r = repr(name)
    return r if len(r) <= 60 else r[:57] + "..."


def paper_label(name: str) -> str:
    """The paper's method label of an initializer name (the name itself when it has none)."""
    try:
        return initializer_spec(name).paper_label
    except ConfigError:
        return name
