"""Fig. ablation_<key>: final-window metrics per method against one swept config key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from guardrl.analysis.ablation import METRICS
from guardrl.plots.style import colour, in_order, label, plt, save


def plot(table: pd.DataFrame, key: str, out: str | Path, base_value: float | None = None,
         scale: str | None = None) -> None:
    """``table``: the ablation table (:data:`guardrl.analysis.ablation.COLUMNS`); draws ``key``'s rows.

    One panel per metric, seed means with their 95% intervals; the base value is marked.
    """
    part = table[table["key"] == key]
    if part.empty:
        raise ValueError(f"the ablation table has no rows for {key!r}; it has {sorted(set(table['key']))}")
    xs = np.sort(part["value"].unique().astype(float))
    logx = bool(np.all(xs > 0) and xs.max() / xs.min() >= 4)
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.8), squeeze=False)
    methods = in_order(part["method"])
    for ax, metric in zip(axes.flat, METRICS):
        rows = part[part["metric"] == metric]
        for i, method in enumerate(methods):
            line = rows[rows["method"] == method].sort_values("value")
            # a small offset per method keeps overlapping intervals readable
            x = line["value"].to_numpy(float) * (1 + 0.03 * (i - 1.5)) if logx else line["value"].to_numpy(float)
            err = np.vstack([line["mean"] - line["ci_low"], line["ci_high"] - line["mean"]])
            ax.errorbar(x, line["mean"], yerr=err, color=colour(method), label=label(method), marker="o", ms=3.5,
                        lw=1.3, capsize=2)
        if base_value is not None:
            ax.axvline(base_value, color="0.6", ls=":", lw=1)
        if logx:
            ax.set_xscale("log")
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.minorticks_off()
        ax.set_title(METRICS[metric])
        ax.set_xlabel(key)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best")
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None, key: str = "") -> None:
    """The figure rule (:mod:`guardrl.figures`): the ablation table's rows of one swept key, the base's value dotted."""
    table = pd.read_csv(tables[0])
    base = table[(table["key"] == key) & (table["variant"] == "base")]["value"]
    plot(table, key, out, base_value=float(base.iloc[0]) if len(base) else None, scale=scale)
