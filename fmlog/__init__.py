"""fmlog: Flow-Matching-seeded, batched trajectory optimization for a UR5e, recorded end to end.

Data flow (one package per stage):

    scene -> render -> segment -> reconstruct -> seed -> optimize -> check
       \\______________ every result -> record -> analyze (Polars)

`import fmlog` stays light: heavy libraries are imported inside their stage.
"""

__version__ = "0.1.0"

from fmlog.errors import (  # noqa: F401
    CheckpointError,
    ConfigError,
    FmlogError,
    PerceptionError,
    PlanningError,
    ProblemError,
    RecordingError,
)
