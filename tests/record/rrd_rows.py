"""Test helper: what an .rrd holds, read back with Rerun's own reader."""

from fmlog.record import topics as tp


def rrd_rows(path, entity: str) -> list[dict]:
    """The rows of `entity` in the .rrd at `path` (Rerun's own reader; timestamp timelines left out)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    (store,) = reader.recordings()
    rows = []
    for c in reader.stream(store=store):
        if str(c.entity_path) == entity:
            b = c.to_record_batch()
            rows += b.select([f.name for f in b.schema if "timestamp" not in str(f.type)]).to_pylist()
    return rows


def rrd_problem_ids(path) -> list[str]:
    """The problem ids the .rrd's scenes name, in `problem` timeline order (chunks come in any order)."""
    rows = sorted((r["problem"], t) for r in rrd_rows(path, tp.SCENE_PROBLEM) for t in (r.get("TextDocument:text") or []))
    return [t for _, t in rows]
