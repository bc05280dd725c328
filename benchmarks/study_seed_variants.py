"""Side-by-side study of seed-network variants evaluated on the same problems and budgets.

Each argument is LABEL=EVAL_DIR, an `fmlog eval` folder made with that variant's checkpoints (same
dataset, splits and budgets). FM rows are relabelled `fm-1 [LABEL]`, `fm-2 [LABEL]`; every other
initializer (linear-batch, transformer-batch, ...) keeps its name, taken from the first folder that
holds it. Prints Markdown: success rate with Wilson 95 % intervals per split and budget, mean
seeding time, and exact McNemar tests of every variant against the reference (first FM) variant
and against Transformer-batch.

    .venv/bin/python benchmarks/study_seed_variants.py waypoints=recordings/eval/v-wp bspline=recordings/eval/v-bs
"""

from __future__ import annotations

import argparse

import polars as pl

from fmlog.analyze import load_eval, paired_test
from fmlog.analyze.provenance import eval_provenance
from fmlog.analyze.stats import wilson_interval

def combined(pairs: list[tuple[str, str]]) -> tuple[pl.DataFrame, list[str]]:
    """-> (all rows, labels of the folders that hold FM rows, in argument order)."""
    frames, fm_labels, seen = [], [], set()
    for label, path in pairs:
        df = load_eval(path, quiet_salvage=True)
        fm = pl.col("init").str.starts_with("fm-")
        if df.filter(fm).height:
            fm_labels.append(label)
            frames.append(df.filter(fm).with_columns(init=pl.format("{} [{}]", "init", pl.lit(label))))
        other = df.filter(~fm & ~pl.col("init").is_in(sorted(seen)))
        seen |= set(other["init"].unique().to_list())
        frames.append(other)
    return pl.concat(frames, how="vertical_relaxed"), fm_labels


def rate_table(df: pl.DataFrame) -> list[str]:
    budgets = sorted(set(df["budget"].to_list()))
    out = ["| initializer | split | n | " + " | ".join("Init." if b == 0 else f"{b} it." for b in budgets)
           + " | seeding mean [ms] |", "|" + "---|" * (len(budgets) + 4)]
    for (init, split), g in sorted(df.group_by(["init", "split"]), key=lambda kv: (kv[0][1], kv[0][0])):
        cells = []
        for b in budgets:
            s = g.filter(pl.col("budget") == b)["success"]
            k, n = int(s.sum()), s.len()
            lo, hi = wilson_interval(k, n)
            cells.append(f"{100 * k / n:.1f}% [{100 * lo:.0f}–{100 * hi:.0f}]" if n else "–")
        n = g["problem_id"].n_unique()
        out.append(f"| {init} | {split} | {n} | " + " | ".join(cells) + f" | {1e3 * g['seed_s'].mean():.1f} |")
    return out


def paired_table(df: pl.DataFrame, labels: list[str]) -> list[str]:
    ref = labels[0]
    out = ["| left | right | split | it. | n | left | right | left only | right only | p | left > right |",
           "|" + "---|" * 11]
    for label in labels:
        for k in (1, 2):
            left = f"fm-{k} [{label}]"
            rights = ["transformer-batch", "linear-batch"] + ([f"fm-{k} [{ref}]"] if label != ref else [])
            for right in rights:
                t = paired_test(df, left, right)
                for r in t.iter_rows(named=True):
                    out.append(f"| {left} | {right} | {r['group'].split(' ')[0]} | {r['budget']} | {r['n']} | "
                               f"{r['left_rate']:.1f}% | {r['right_rate']:.1f}% | {r['left_only']} | {r['right_only']} | "
                               f"{r['p_value']:.3g} | {r['verdict']} |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=EVAL_DIR")
    args = ap.parse_args()
    pairs = [tuple(a.split("=", 1)) for a in args.runs]
    if any(len(p) != 2 for p in pairs):
        raise SystemExit("each argument is LABEL=EVAL_DIR")
    df, fm_labels = combined(pairs)
    lines = ["## Seed-network variants, side by side", ""]
    for label, path in pairs:
        prov = eval_provenance(path)
        ck = {k: v[0].get("path") for k, v in prov["checkpoints"].items()}
        lines.append(f"- `{label}`: `{path}`, dataset {prov['datasets']}, checkpoints {ck}")
    lines += ["", "### Success rate [Wilson 95 %]", ""] + rate_table(df)
    lines += ["", "### Paired exact McNemar", ""] + paired_table(df, fm_labels)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
