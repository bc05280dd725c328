"""Where the worker loop of `fmlog.batch.worker` runs: `local` (spawned processes) or `ray` (actors)."""
