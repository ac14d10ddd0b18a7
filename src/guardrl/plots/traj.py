"""Fig. traj: one policy per method from starts facing the obstacle, coloured by outcome.

Simulated runs are dotted; "real" runs (when the table has them) solid. A table of both
deployment modes (the robot's recordings) draws one row per mode.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from guardrl.plots.style import OUTCOME_COLOURS, in_order, label, plt, save


def plot(table: pd.DataFrame, out: str | Path, goal: tuple[float, float], obstacle: tuple[float, float],
         obstacle_radius: float, collision_distance: float, goal_radius: float, half: float,
         scale: str | None = None) -> None:
    methods = in_order(table["method"])
    modes = sorted(table["mode"].unique(), reverse=True) if "mode" in table else [None]  # w/o CBF first
    fig, axes = plt.subplots(len(modes), len(methods), figsize=(3.0 * len(methods), 3.2 * len(modes)), squeeze=False)
    for ax, (mode, method) in zip(axes.flat, [(mo, me) for mo in modes for me in methods]):
        part = table[(table["method"] == method) & ((table["mode"] == mode) if mode is not None else True)]
        if part.empty:
            ax.set_axis_off()
            continue
        for (plant, _), run in part.groupby(["plant", "start"]):
            ax.plot(run["x"], run["y"], ls=":" if plant == "sim" else "-", lw=1.1,
                    color=OUTCOME_COLOURS[run["outcome"].iloc[0]])
        ax.add_patch(Circle(obstacle, obstacle_radius, color="tab:red", alpha=0.7))
        ax.add_patch(Circle(obstacle, collision_distance, fill=False, ls="--", color="purple"))
        ax.add_patch(Circle(goal, goal_radius, color="tab:green"))
        ax.plot([-half, half, half, -half, -half], [-half, -half, half, half, -half], color="0.6", lw=0.8)
        ax.set_xlim(-half - 0.1, half + 0.1)
        ax.set_ylim(-half - 0.1, half + 0.1)
        ax.set_aspect("equal")
        mode_note = "" if len(modes) == 1 else (", w/ CBF" if mode == "with_cbf" else ", w/o CBF")
        ax.set_title(f"{label(method)} (seed {part['seed'].iloc[0]}{mode_note})")
        ax.set_xticks([])
        ax.set_yticks([])
    handles = [Line2D([], [], color=c, label=k) for k, c in OUTCOME_COLOURS.items()]
    handles += [Line2D([], [], color="k", ls=":", label="sim"), Line2D([], [], color="k", label="real")]
    fig.legend(handles=handles, loc="lower center", ncol=5, frameon=False, bbox_to_anchor=(0.5, -0.06))
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): a trajectory table in, the figure out."""
    plot(pd.read_csv(tables[0]), out, goal=cfg.values.goal, obstacle=cfg.values.obstacle,
         obstacle_radius=cfg.env.obstacle_radius, collision_distance=cfg.env.collision_distance,
         goal_radius=cfg.env.goal_radius, half=cfg.env.arena_half_size, scale=scale)
