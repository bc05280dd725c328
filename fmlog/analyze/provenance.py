"""What an evaluation came from: the dataset hash and the checkpoints, read from its recordings.

Sits beside `load_eval`: `fmlog eval` writes into every recording's metadata the dataset path and
content hash, the subset rule and `checkpoint_provenance` of each checkpoint it loaded; this module
collects them from an eval folder and renders the Markdown lines that head `tables.md`, so every
table says what it came from. Several distinct values (a folder evaluated with different inputs)
are all listed, flagged.
"""

from __future__ import annotations

from pathlib import Path


CHECKPOINT_KEYS = ("path", "epoch", "shipped_epoch", "selection", "dataset_hash", "git_revision")


def eval_provenance(paths_or_dir) -> dict:
    """{"datasets": [(path, hash)], "subset_rules": [...], "checkpoints": {kind: [summary]},
    "git_revisions": [...]}: the distinct values over the eval recordings (files or folders)."""
    from fmlog.record.read import command_metadata

    out = {"datasets": [], "subset_rules": [], "checkpoints": {}, "git_revisions": []}

    def add(lst, v):
        if v not in lst:
            lst.append(v)

    for _path, meta in command_metadata(paths_or_dir, "eval"):
        add(out["datasets"], (str(meta.get("data", "?")), str(meta.get("dataset_hash", "not recorded"))))
        add(out["subset_rules"], str(meta.get("subset_rule", "not recorded")))
        add(out["git_revisions"], str(meta.get("git_revision", "unknown")))
        for kind, summary in (meta.get("checkpoints") or {}).items():
            add(out["checkpoints"].setdefault(kind, []), {k: summary.get(k) for k in CHECKPOINT_KEYS})
    return out


def provenance_markdown(prov: dict) -> list[str]:
    """Markdown bullet lines (empty when the recordings hold no eval metadata)."""
    if not prov["datasets"]:
        return []
    flag = lambda xs: " **(mixed inputs: several values)**" if len(xs) > 1 else ""  # noqa: E731
    lines = ["Provenance (from the recordings' metadata):", ""]
    lines += [f"- dataset `{p}`, content hash `{h}`{flag(prov['datasets'])}" for p, h in prov["datasets"]]
    lines += [f"- problems: {r}{flag(prov['subset_rules'])}" for r in prov["subset_rules"]]
    lines += [f"- evaluated at git revision `{g}`{flag(prov['git_revisions'])}" for g in prov["git_revisions"]]
    for kind, summaries in sorted(prov["checkpoints"].items()):
        for s in summaries:
            shipped = f", shipped epoch {s['shipped_epoch']}" if s.get("shipped_epoch") is not None else ""
            lines.append(f"- {kind} checkpoint `{Path(str(s['path'])).name if s.get('path') else '?'}` "
                         f"({s.get('path')}): epoch {s.get('epoch')}{shipped}, selection "
                         f"{s.get('selection') or 'not recorded'}, trained on dataset "
                         f"`{s.get('dataset_hash') or 'not recorded'}` at git `{s.get('git_revision')}`"
                         f"{flag(summaries)}")
    return lines + [""]
