"""PNG figures of the evaluation beside the paper (matplotlib, Agg backend; the end of `analyze`).

`success_plot`: success rate vs optimization iterations per initializer, seen and unseen panels,
ours solid (shaded: Wilson 95 % interval) and the paper dashed. `time_plot`: one panel per budget, a bar per initializer stacked
seeding + optimization, the paper's mean planning time as a marker. Inputs: `with_paper` frames.
"""

from __future__ import annotations

from pathlib import Path

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, SEEN_GROUP, UNSEEN_GROUP, init_order

COLORS = {"linear": "#8c8c8c", "linear-batch": "#4d4d4d", "transformer": "#6baed6",
          "transformer-batch": "#08519c", "fm-1": "#fd8d3c", "fm-2": "#d62728"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _color(init: str, k: int) -> str:
    return COLORS.get(init, f"C{k % 10}")


def _label(b: int) -> str:
    return "Init." if b == 0 else str(b)


def success_plot(joined: pl.DataFrame, path) -> Path:
    """Success rate [%] vs iterations (evenly spaced ticks Init./5/25/100), seen | unseen -> PNG."""
    from matplotlib.lines import Line2D

    plt = _pyplot()
    budgets = sorted(set(joined["budget"].to_list()))
    x_of = {b: k for k, b in enumerate(budgets)}
    inits = init_order(joined["init"].unique().to_list())
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True, constrained_layout=True)
    for ax, group in zip(axes, (SEEN_GROUP, UNSEEN_GROUP)):
        g = joined.filter(pl.col("group") == group).sort("budget")
        for k, init in enumerate(inits):
            d = g.filter(pl.col("init") == init)
            for col, style, marker in (("success_rate", "-", "o"), ("paper_success_rate", "--", "x")):
                pts = d.filter(pl.col(col).is_not_null())
                if pts.height and col == "success_rate" and "ci_low" in pts.columns:
                    ax.fill_between([x_of[b] for b in pts["budget"]], pts["ci_low"].to_list(), pts["ci_high"].to_list(),
                                    color=_color(init, k), alpha=0.10, lw=0)
                if pts.height:
                    ax.plot([x_of[b] for b in pts["budget"]], pts[col].to_list(), style, marker=marker,
                            color=_color(init, k), lw=2 if style == "-" else 1.3, ms=6,
                            alpha=1.0 if style == "-" else 0.75)
        n = g["n"].drop_nulls()
        count = int(n.max()) if n.len() else 0
        ax.set_title(f"{group}: {count} problem{'' if count == 1 else 's'} (ours)")
        ax.set_xticks(range(len(budgets)), [_label(b) for b in budgets])
        ax.set_xlabel("optimization iterations")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate [%]")
    handles = [Line2D([], [], color=_color(i, k), lw=2, label=PAPER_METHOD.get(i, i)) for k, i in enumerate(inits)]
    handles += [Line2D([], [], color="k", ls="-", marker="o", label="ours"),
                Line2D([], [], color="k", ls="--", marker="x", label="paper")]
    fig.legend(handles=handles, loc="outside right center", fontsize=9, frameon=False)
    fig.suptitle("Success rate vs optimization iterations (ours solid, paper dashed)")
    return _save(fig, path)


def time_plot(joined: pl.DataFrame, path) -> Path:
    """Per budget: mean seeding + mean optimization [s] stacked per initializer; paper mean as ◆ -> PNG."""
    from matplotlib.patches import Patch
    from matplotlib.lines import Line2D

    plt = _pyplot()
    budgets = sorted(set(joined["budget"].to_list()))
    inits = init_order(joined["init"].unique().to_list())
    fig, axes = plt.subplots(1, len(budgets), figsize=(3.4 * len(budgets) + 1, 5.0), constrained_layout=True,
                             squeeze=False)
    by = {(r["init"], r["budget"]): r for r in joined.iter_rows(named=True)}
    for ax, b in zip(axes[0], budgets):
        for k, init in enumerate(inits):
            r = by.get((init, b), {})
            seed, opt, paper = r.get("seed_mean_s"), r.get("optimize_mean_s"), r.get("paper_planning_s")
            if seed is not None:
                ax.bar(k, seed, color=_color(init, k), width=0.75)
                ax.bar(k, opt or 0.0, bottom=seed, color=_color(init, k), alpha=0.45, hatch="//",
                       edgecolor="white", width=0.75)
            if paper is not None:
                ax.plot(k, paper, "D", color="k", ms=5)
        ax.set_title(f"{_label(b)}" + ("" if b == 0 else " iterations"))
        ax.set_xticks(range(len(inits)), [PAPER_METHOD.get(i, i).replace("Linear Interpolation", "Linear")
                                          for i in inits], rotation=40, ha="right", fontsize=8.5)
        ax.set_ylim(bottom=0)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("planning time [s]")
    handles = [Patch(color="0.35", label="seeding (mean)"),
               Patch(facecolor="0.35", alpha=0.45, hatch="//", edgecolor="white", label="optimization (mean)"),
               Line2D([], [], ls="", marker="D", color="k", label="paper (mean planning)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle("Planning time per initializer: seeding + optimization (each panel its own scale)")
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
