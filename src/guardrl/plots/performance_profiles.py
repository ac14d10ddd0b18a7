"""Fig. performance_profiles: each method's score distribution, one panel per deployment mode.

The share of a method's scores (a seed's final-window mean return on one scenario) above each
threshold tau, with the stratified bootstrap's pointwise 95% band, as rliable draws them. Drawn
from the reporting rule's ``profiles.csv`` (:func:`guardrl.analysis.reporting.profiles`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from guardrl.plots.style import colour, in_order, label, plt, save

_TITLES = {"with_cbf": "w/ CBF", "without_cbf": "w/o CBF"}


def plot(table: pd.DataFrame, out: str | Path, scale: str | None = None) -> None:
    """``table``: the profiles (method, mode, tau, share, low, high)."""
    modes = [m for m in _TITLES if m in set(table["mode"])]
    fig, axes = plt.subplots(1, len(modes), figsize=(4.2 * len(modes), 3.0), squeeze=False)
    for ax, mode in zip(axes[0], modes):
        part = table[table["mode"] == mode]
        for method in in_order(part["method"].unique()):
            rows = part[part["method"] == method].sort_values("tau")
            ax.plot(rows["tau"], rows["share"], color=colour(method), label=label(method), lw=1.5)
            ax.fill_between(rows["tau"], rows["low"], rows["high"], color=colour(method), alpha=0.2, lw=0)
        ax.set_title(f"final window, {_TITLES[mode]}")
        ax.set_xlabel(r"return threshold $\tau$")
        ax.set_ylim(-0.02, 1.02)
    axes[0][0].set_ylabel(r"share of scores $> \tau$")
    axes[0][-1].legend(loc="lower left", frameon=False)
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the profiles table in, the figure out."""
    plot(pd.read_csv(tables[0]), out, scale=scale)
