"""Fig. rew_ep_length: reward w/ CBF, reward w/o CBF and % CBF activations against training steps."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from guardrl.plots.style import colour, in_order, label, plt, save

PANELS = (("with_cbf", "return", "Average reward w/ CBF"),
          ("without_cbf", "return", "Average reward w/o CBF"),
          ("with_cbf", "zone_share", "% CBF activations (w/ CBF)"))


def plot(summary: pd.DataFrame, out: str | Path, scale: str | None = None) -> None:
    """``summary``: the method summary table (method, step, mode, metric, mean, ci_low, ci_high)."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    for ax, (mode, metric, title) in zip(axes, PANELS):
        part = summary[(summary["mode"] == mode) & (summary["metric"] == metric)]
        factor = 100.0 if metric == "zone_share" else 1.0
        for method in in_order(part["method"]):
            line = part[part["method"] == method].sort_values("step")
            ax.plot(line["step"], factor * line["mean"], color=colour(method), label=label(method), lw=1.4)
            ax.fill_between(line["step"], factor * line["ci_low"], factor * line["ci_high"],
                            color=colour(method), alpha=0.2, lw=0)
        ax.set_title(title)
        ax.set_xlabel("training steps")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the method summary table in, the figure out."""
    plot(pd.read_csv(tables[0]), out, scale=scale)
