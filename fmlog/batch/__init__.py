"""Batch runs over many problems: the expert dataset (`generate`), its Parquet/array view
(`dataset`), the evaluation (`eval`), and the one worker loop (`shards`, `worker`) that runs them on
local processes or Ray actors (`backends`). Built on `fmlog.plan`; records through `fmlog.record`.
"""
