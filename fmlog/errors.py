"""The exception hierarchy of fmlog.

Every error a user can cause is an `FmlogError`; its message names the file or field, the bad
value and what is allowed. The CLI turns one into a single line and exit code 2.
"""


class FmlogError(Exception):
    """Root of every error fmlog raises on purpose."""


class ConfigError(FmlogError):
    """A configuration value is out of its allowed range or of the wrong kind.

    field: the config field at fault ("PlanConfig.num_seeds"), when one is; a command that maps
    config fields to its flags (`FLAGS` of the command module) then names the flag as well.
    """

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


class ProblemError(FmlogError):
    """A planning problem (file or object) is malformed or infeasible as posed."""


class PerceptionError(FmlogError):
    """Rendering, segmentation or reconstruction got unusable input (empty/NaN cloud, ...)."""


class PlanningError(FmlogError):
    """The optimizer or an initializer was given inputs it cannot work with."""


class CheckpointError(FmlogError):
    """A checkpoint is missing, corrupt, or belongs to another config or schema."""


class RecordingError(FmlogError):
    """A recording is missing, truncated beyond salvage, or of an unknown layout."""
