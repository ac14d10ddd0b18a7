"""The critic's value ``min(Q1, Q2)(s, mu(s))`` on a grid of agent positions over the arena.

The goal and obstacle are fixed (config ``values``); at each bin centroid the agent faces the
obstacle (the paper's figure) or the goal (the results text's other reading, which finding
F6c needs): column ``facing``. Cells inside the obstacle (and in collision) are kept, and
flagged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import torch
from stable_baselines3.sac.policies import SACPolicy

from guardrl.run_folder import load_snapshot, reading
from guardrl.config import Config
from guardrl.env import observe
from guardrl.evaluate import read_run

__all__ = ["FACINGS", "grid_states", "value_grid", "run_values"]

#: What the agent faces at every cell of a map.
FACINGS = ("obstacle", "goal")


def grid_states(cfg: Config, facing: str = "obstacle") -> pd.DataFrame:
    """Bin centroids ``(x, y)`` of an n x n grid over the arena, the heading facing the obstacle or the goal."""
    if facing not in FACINGS:
        raise ValueError(f"unknown facing {facing!r}; expected one of {list(FACINGS)}")
    half, n = cfg.env.arena_half_size, cfg.values.grid
    edges = np.linspace(-half, half, n + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    x, y = np.meshgrid(centres, centres, indexing="xy")
    x, y = x.ravel(), y.ravel()
    ox, oy = cfg.values.obstacle
    tx, ty = (ox, oy) if facing == "obstacle" else cfg.values.goal
    theta = np.arctan2(ty - y, tx - x)
    dist = np.hypot(x - ox, y - oy)
    return pd.DataFrame({
        "facing": facing, "x": x, "y": y, "theta": theta,
        "in_obstacle": dist < cfg.env.obstacle_radius,
        "in_collision": dist < cfg.env.collision_distance,
    })


def value_grid(policy: SACPolicy, cfg: Config, facing: str = "obstacle") -> pd.DataFrame:
    """The grid of :func:`grid_states` with ``q1``, ``q2`` and ``value = min(q1, q2)``."""
    table = grid_states(cfg, facing)
    pose = table[["x", "y", "theta"]].to_numpy()
    n = len(table)
    obs = observe(pose, np.broadcast_to(cfg.values.goal, (n, 2)), np.broadcast_to(cfg.values.obstacle, (n, 2)))
    with torch.no_grad():
        obs_t = torch.as_tensor(obs, dtype=torch.float32)
        action = policy.actor(obs_t, deterministic=True)  # in SB3's squashed [-1, 1] space
        q1, q2 = policy.critic(obs_t, action)
    table["q1"] = q1.squeeze(-1).numpy().astype(np.float64)
    table["q2"] = q2.squeeze(-1).numpy().astype(np.float64)
    table["value"] = np.minimum(table["q1"], table["q2"])
    return table


def run_values(run_dir: str | Path, cfg: Config, steps: list[int] | None = None) -> pd.DataFrame:
    """Value grids, facing the obstacle and the goal, of a run's snapshots at ``steps`` (default:
    every snapshot, so that the claims' budget study can map any budget; the figures draw the
    config's heatmap steps)."""
    with reading(run_dir):  # the folder is not moved (superseded) while its files are read
        recorded = read_run(run_dir, cfg)
        policies = {step: load_snapshot(run_dir, step) for step in steps or cfg.snapshot_steps()}
    parts = []
    for step, policy in policies.items():
        for facing in FACINGS:
            table = value_grid(policy, cfg, facing)
            table.insert(0, "step", step)
            table.insert(0, "seed", recorded["seed"])
            table.insert(0, "method", recorded["method"])
            parts.append(table)
    return pd.concat(parts, ignore_index=True)
