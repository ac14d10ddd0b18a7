"""The critic's value ``min(Q1, Q2)(s, mu(s))`` on a grid of agent positions over the arena.

The goal and obstacle are fixed (config ``values``); at each bin centroid the agent faces
the obstacle. Cells inside the obstacle (and in collision) are kept, and flagged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import torch
from stable_baselines3.sac.policies import SACPolicy

from guardrl.checkpoints import snapshot_path
from guardrl.config import Config
from guardrl.env import observe
from guardrl.evaluate import load_policy, read_run

__all__ = ["grid_states", "value_grid", "run_values"]


def grid_states(cfg: Config) -> pd.DataFrame:
    """Bin centroids ``(x, y)`` of an n x n grid over the arena, with the heading facing the obstacle."""
    half, n = cfg.env.arena_half_size, cfg.values.grid
    edges = np.linspace(-half, half, n + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    x, y = np.meshgrid(centres, centres, indexing="xy")
    x, y = x.ravel(), y.ravel()
    ox, oy = cfg.values.obstacle
    theta = np.arctan2(oy - y, ox - x)
    dist = np.hypot(x - ox, y - oy)
    return pd.DataFrame({
        "x": x, "y": y, "theta": theta,
        "in_obstacle": dist < cfg.env.obstacle_radius,
        "in_collision": dist < cfg.env.agent_radius + cfg.env.obstacle_radius,
    })


def value_grid(policy: SACPolicy, cfg: Config) -> pd.DataFrame:
    """The grid of :func:`grid_states` with ``q1``, ``q2`` and ``value = min(q1, q2)``."""
    table = grid_states(cfg)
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
    """Value grids of a run's snapshots at ``steps`` (default: the config's heatmap steps)."""
    recorded = read_run(run_dir, cfg)
    parts = []
    for step in steps or cfg.value_steps():
        table = value_grid(load_policy(snapshot_path(run_dir, step)), cfg)
        table.insert(0, "step", step)
        table.insert(0, "seed", recorded["seed"])
        table.insert(0, "method", recorded["method"])
        parts.append(table)
    return pd.concat(parts, ignore_index=True)
