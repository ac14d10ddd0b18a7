"""Fig. budget_sweep: CBF Decay's findings against the training length T (one panel per finding).

Each point is a set of runs trained to its own T (Decay's beta reaches 0 at T), with its
bootstrap 95% interval as an error bar, coloured by its verdict; the threshold is dashed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from guardrl.analysis.claims import BUDGET_IDS
from guardrl.plots.claims_along_run import VERDICT_COLOURS, VERDICTS
from guardrl.plots.style import plt, save


def plot(table: pd.DataFrame, out: str | Path, scale: str | None = None) -> None:
    """``table``: the budget sweep (variant, total_steps, id, value, ci_low, ci_high, threshold, verdict, ...)."""
    ids = [i for i in BUDGET_IDS if i in set(table["id"])]
    colours = dict(zip(VERDICTS, VERDICT_COLOURS))
    cols = 3
    rows = int(np.ceil(len(ids) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.3 * rows), squeeze=False)
    for ax, cid in zip(axes.flat, ids):
        part = table[table["id"] == cid].sort_values("total_steps")
        steps = part["total_steps"].to_numpy(dtype=float)
        value, low, high = (part[c].to_numpy(dtype=float) for c in ("value", "ci_low", "ci_high"))
        ax.plot(steps, value, color="0.6", lw=0.8, zorder=1)
        for x, v, lo, hi, verdict in zip(steps, value, low, high, part["verdict"]):
            c = colours.get(verdict, "0.5")
            if np.isfinite(lo):
                ax.errorbar([x], [v], yerr=[[v - lo], [hi - v]], fmt="o", color=c, ecolor=c, capsize=3, zorder=2)
            elif np.isfinite(v):
                ax.plot([x], [v], "o", mfc="none", color=c, zorder=2)
        ax.axhline(part["threshold"].iloc[0], color="k", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_xticks(steps, [f"{s / 1000:g}k" for s in steps])
        ax.minorticks_off()
        ax.set_title(f"{cid} {part['claimed'].iloc[0]}: {part['finding'].iloc[0]}", fontsize=7)
        ax.set_xlabel("T (steps per run)", fontsize=7)
    for ax in list(axes.flat)[len(ids):]:
        ax.set_visible(False)
    fig.legend(handles=[Line2D([], [], marker="o", ls="", color=c, label=v) for v, c in colours.items()],
               loc="upper center", ncol=len(colours), frameon=False, fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the budget-sweep table in, the figure out."""
    plot(pd.read_csv(tables[0]), out, scale=scale)
