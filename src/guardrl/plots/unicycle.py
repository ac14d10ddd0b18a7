"""Fig. unicycle: the robot, its heading, the shifted point and the barrier, drawn from CBFParams."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Circle, FancyArrowPatch

from guardrl.cbf import CBFParams, shifted_point
from guardrl.config import EnvConfig
from guardrl.plots.style import plt, save


def plot(params: CBFParams, env: EnvConfig, out: str | Path, scale: str | None = None) -> None:
    """Draw :func:`figure` to ``out``."""
    save(figure(params, env), out, scale)


def figure(params: CBFParams, env: EnvConfig, pose: tuple[float, float, float] = (0.0, 0.0, np.radians(25)),
           obstacle: tuple[float, float] = (0.75, 0.45)) -> plt.Figure:
    """Every length is the code's own: eps, delta + eps, the env's collision distance."""
    agent_radius, obstacle_radius = env.agent_radius, env.obstacle_radius
    pose = np.asarray(pose, dtype=float)
    shifted = shifted_point(pose, params)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.add_patch(Circle(pose[:2], agent_radius, fill=False, color="tab:blue", lw=1.5, label="robot"))
    heading = np.array([np.cos(pose[2]), np.sin(pose[2])])
    ax.add_patch(FancyArrowPatch(pose[:2], pose[:2] + 1.6 * agent_radius * heading, arrowstyle="-|>",
                                 mutation_scale=12, color="k"))
    ax.plot(*pose[:2], "o", color="tab:blue")
    ax.plot(*shifted, "o", color="tab:orange", label=f"x' (eps = {params.eps} m ahead)")
    ax.add_patch(Circle(obstacle, obstacle_radius, color="tab:red", alpha=0.7, label="obstacle"))
    ax.add_patch(Circle(obstacle, env.collision_distance, fill=False, ls="--", color="purple",
                        label=f"collision (r_agent + r_obs = {env.collision_distance:.2f} m)"))
    ax.add_patch(Circle(obstacle, params.zone_radius, fill=False, ls=":", color="tab:green", lw=1.5,
                        label=f"h = 0 (delta + eps = {params.zone_radius:.2f} m)"))
    ax.text(*(pose[:2] + np.array([0.02, -0.07])), "x")
    ax.text(*(shifted + np.array([0.0, 0.03])), "x'")
    ax.annotate("", xy=(pose[0] + 0.3, pose[1]), xytext=pose[:2], arrowprops={"arrowstyle": "-", "color": "0.6"})
    ax.text(pose[0] + 0.2, pose[1] + 0.02, "theta", color="0.4", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-0.35, obstacle[0] + params.zone_radius + 0.1)
    ax.set_ylim(-0.35, obstacle[1] + params.zone_radius + 0.1)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("Unicycle and the shifted-point CBF")
    return fig


def draw(tables: list[str], out: str, cfg, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): no table, the config's CBF and env drawn."""
    plot(cfg.cbf, cfg.env, out, scale=scale)
