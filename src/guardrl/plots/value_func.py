"""Fig. value_func: seed-averaged critic value heatmaps, one shared colour scale."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.patches import Circle

from guardrl.plots.style import label, plt, save


def plot(values: pd.DataFrame, panels: list[tuple[str, int]], out: str | Path, goal: tuple[float, float],
         obstacle: tuple[float, float], obstacle_radius: float, goal_radius: float, half: float,
         total_steps: int, scale: str | None = None, columns: int | None = None) -> None:
    """``values``: seed-averaged grid (method, step, facing, x, y, value); ``panels``: (method, step)
    pairs. Draws the maps facing the obstacle (the paper's caption)."""
    values = values[values["facing"] == "obstacle"]
    columns = columns or len(panels)
    rows = int(np.ceil(len(panels) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(3.3 * columns, 3.1 * rows), squeeze=False)
    chosen = pd.concat([values[(values["method"] == m) & (values["step"] == s)] for m, s in panels])
    vmin, vmax = chosen["value"].min(), chosen["value"].max()
    image = None
    for ax, (method, step) in zip(axes.flat, panels):
        cell = values[(values["method"] == method) & (values["step"] == step)]
        grid = cell.pivot(index="y", columns="x", values="value").sort_index()
        image = ax.imshow(grid.to_numpy(), origin="lower", extent=(-half, half, -half, half),
                          vmin=vmin, vmax=vmax, cmap="viridis")
        ax.add_patch(Circle(obstacle, obstacle_radius, fill=False, color="tab:red", lw=1.5))
        ax.add_patch(Circle(goal, goal_radius, color="tab:green"))
        ax.set_title(f"{label(method)}, {step:,} steps ({100 * step / total_steps:.0f}%)")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.85, label="min(Q1, Q2)(s, mu(s))")
    save(fig, out, scale)


def panel_list(methods: list[str], steps: list[int], which: str) -> list[tuple[str, int]]:
    """(method, step) panels: the paper's three ("paper"), or every method at every heatmap step ("all")."""
    if which == "all":
        return [(m, s) for s in steps for m in methods]
    return [("cbf_decay", steps[0]), ("cbf_filter", steps[-1]), ("cbf_decay", steps[-1])]


def draw(tables: list[str], out: str, cfg, scale: str | None = None, panels: str = "paper") -> None:
    """The figure rule (:mod:`guardrl.figures`): the seed-averaged value grids in (one table per
    method), the ``panels`` ("paper" or "all") at the config's heatmap steps out."""
    values = pd.concat([pd.read_csv(p) for p in tables], ignore_index=True)
    methods = list(dict.fromkeys(values["method"]))
    chosen = panel_list(methods, cfg.value_steps(), panels)
    plot(values, chosen, out, goal=cfg.values.goal, obstacle=cfg.values.obstacle, obstacle_radius=cfg.env.obstacle_radius,
         goal_radius=cfg.env.goal_radius, half=cfg.env.arena_half_size, total_steps=cfg.train.total_steps,
         scale=scale, columns=len(methods) if panels == "all" else 3)
