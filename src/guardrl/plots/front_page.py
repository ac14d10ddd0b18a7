"""Fig. front_page: every guardrail (a method that uses the QP) on one rollout each, in its colour."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.patches import Circle

from guardrl.methods import spec
from guardrl.plots.style import colour, in_order, label, plt, save


def plot(table: pd.DataFrame, out: str | Path, obstacle_radius: float, zone_radius: float,
         scale: str | None = None) -> None:
    """Top row: the path, the zone and the obstacle; bottom row: omega asked vs applied."""
    methods = in_order(table["method"])
    fig, axes = plt.subplots(2, len(methods), figsize=(3.4 * len(methods), 5.6), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1]})
    for col, method in enumerate(methods):
        part = table[table["method"] == method]
        tint = colour(method)
        ax = axes[0, col]
        o = (part["obstacle_x"].iloc[0], part["obstacle_y"].iloc[0])
        ax.add_patch(Circle(o, zone_radius, color=tint, alpha=0.12, label="CBF zone (h <= 0)"))
        ax.add_patch(Circle(o, obstacle_radius, color="tab:red", alpha=0.7))
        ax.plot(part["x"], part["y"], color=tint, lw=1.6)
        active = part[part["cbf_active"]]
        ax.plot(active["x"], active["y"], ".", color=tint, ms=4, label="CBF in the applied action")
        step = max(1, len(part) // 12)
        for _, r in part.iloc[::step].iterrows():  # the policy's heading change vs the applied one
            for omega, c in ((r["omega_rl"], "0.4"), (r["omega"], tint)):
                th = r["theta"] + omega * 1.0
                ax.arrow(r["x"], r["y"], 0.06 * np.cos(th), 0.06 * np.sin(th), color=c, width=0.002)
        ax.set_aspect("equal")
        ax.set_title(label(method))
        ax.set_xticks([])
        ax.set_yticks([])
        ax.legend(loc="lower left", fontsize=6)
        ax = axes[1, col]
        ax.plot(part["t"], part["omega_rl"], color="0.4", label="policy omega")
        ax.plot(part["t"], part["omega"], color=tint, label="applied omega")
        if spec(method).penalise_deviation:
            ax.plot(part["t"], part["shaping"], color=tint, ls="--", label="reward shaping")
        ax.set_xlabel("step")
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the three guardrail rollouts in, the figure out."""
    plot(pd.read_csv(tables[0]), out, obstacle_radius=cfg.env.obstacle_radius, zone_radius=cfg.cbf.zone_radius,
         scale=scale)
