"""The filter demo: trajectories of a policy that steers at the obstacle, w/o and w/ the CBF."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.patches import Circle

from guardrl.cbf import CBFParams
from guardrl.config import EnvConfig
from guardrl.plots.style import plt, save


def plot(table: pd.DataFrame, out: str | Path, env: EnvConfig = EnvConfig(), params: CBFParams = CBFParams(),
         caption: str = "") -> None:
    """One panel per mode; each seed's scene (in the env ``env``) is drawn relative to its obstacle, at the origin."""
    modes = ["without_cbf", "with_cbf"]
    fig, axes = plt.subplots(1, 2, figsize=(8, 4.2), sharex=True, sharey=True)
    for ax, mode in zip(axes, modes):
        part = table[table["mode"] == mode]
        for _, run in part.groupby("seed"):
            dx, dy = run["x"] - run["obstacle_x"], run["y"] - run["obstacle_y"]
            hit = run["in_collision"].any()
            ax.plot(dx, dy, color="tab:red" if hit else "tab:green", lw=1)
            ax.plot(dx.iloc[0], dy.iloc[0], "o", color="k", ms=3)
        ax.add_patch(Circle((0, 0), env.obstacle_radius, color="tab:red", alpha=0.6))
        ax.add_patch(Circle((0, 0), env.collision_distance, fill=False, ls="--", color="purple"))
        ax.add_patch(Circle((0, 0), params.zone_radius, fill=False, ls=":", color="tab:blue"))
        n_hit = part.groupby("seed")["in_collision"].any().sum()
        ax.set_title(f"{mode.replace('_', ' ')}: {n_hit}/{part['seed'].nunique()} collide")
        ax.set_aspect("equal")
        ax.set_xlabel("x - obstacle (m)")
    axes[0].set_ylabel("y - obstacle (m)")
    fig.tight_layout()
    save(fig, out, caption or None)
