"""The limits on what one run may allocate: the library's configs (`PlanConfig`, `EvalConfig`)
validate against them, and the commands' preflight (`fmlog.cli.preflight`) checks flags against the
same numbers before anything is written. They are far above every preset.
"""

from __future__ import annotations

MAX_SEED = 2**32 - 1  # numpy SeedSequence / torch generators take any; recorded as JSON ints
MAX_SEEDS = 1_024  # seeds per problem (the paper uses 10; one seed is 128 x 6 waypoints)
MAX_ITERATIONS = 10_000  # optimizer iterations (the paper's largest budget is 100)
MAX_WORKERS = 64
MAX_PROBLEMS_PER_ENV = 100_000  # the paper's dataset has ~630 per env
MAX_EPOCHS = 100_000
