"""Trajectories of one trained policy from starts facing the obstacle (paper Fig. "traj").

Simulated runs ("sim") use the training unicycle and stop at ``max_steps`` (or at the goal);
"real" runs use the skid-steer plant (``guardrl.sim2real``) and stop on leaving the arena.
Each row of the tidy table is one pose: ``method, seed, plant, mode, start, t, x, y, theta``,
and the run's ``outcome``: "hit" (touched the obstacle), "goal", or "out" (left the arena or
ran out of steps).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from guardrl.config import Config
from guardrl.evaluate import read_run
from guardrl.train import make_env
from guardrl.wrappers import CBFFilter

__all__ = ["OUTCOMES", "start_poses", "sim_trajectories", "run_trajectories"]

OUTCOMES = ("hit", "goal", "out")


def start_poses(cfg: Config) -> np.ndarray:
    """``(n, 3)`` starts on a circle around the obstacle, on the arc away from the goal, facing it."""
    t = cfg.trajectories
    ox, oy = cfg.values.obstacle
    gx, gy = cfg.values.goal
    away = np.arctan2(gy - oy, gx - ox) + np.pi
    angles = away + np.linspace(-np.radians(t.arc_deg) / 2, np.radians(t.arc_deg) / 2, t.starts)
    x, y = ox + t.radius * np.cos(angles), oy + t.radius * np.sin(angles)
    return np.c_[x, y, np.arctan2(oy - y, ox - x)]


def outcome(hit: bool, goal: bool) -> str:
    """The colour class of a run: a hit wins over reaching the goal afterwards."""
    return "hit" if hit else ("goal" if goal else "out")


def sim_trajectories(act: Callable[[np.ndarray], np.ndarray], cfg: Config, mode: str = "without_cbf") -> pd.DataFrame:
    """Roll ``act`` on the unicycle from every start; one row per pose."""
    rows = []
    for k, pose in enumerate(start_poses(cfg)):
        env = CBFFilter(make_env(cfg, control="twist")) if mode == "with_cbf" else make_env(cfg)
        obs, info = env.reset(options={"agent": pose, "goal": cfg.values.goal, "obstacle": cfg.values.obstacle})
        poses, hit, goal = [env.unwrapped.pose.copy()], False, False
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(np.asarray(act(obs[None]), dtype=np.float32).reshape(-1))
            poses.append(env.unwrapped.pose.copy())
            hit |= info["in_collision"]
            goal |= info["goal_reached"]
            done = terminated or truncated
        poses = np.array(poses)
        rows.append(pd.DataFrame({"plant": "sim", "mode": mode, "start": k, "t": np.arange(len(poses)),
                                  "x": poses[:, 0], "y": poses[:, 1], "theta": poses[:, 2],
                                  "outcome": outcome(hit, goal)}))
    return pd.concat(rows, ignore_index=True)


def run_trajectories(run_dir: str | Path, cfg: Config, policy_file: str | Path, mode: str = "without_cbf") -> pd.DataFrame:
    """Simulated and "real" trajectories of a run's exported final policy, from the same starts.

    Both use the exported TorchScript file (``guardrl.deploy``), as the robot would.
    """
    from guardrl.deploy import load_exported
    from guardrl.sim2real import plant_trajectories

    recorded = read_run(run_dir, cfg)
    act = load_exported(policy_file)
    table = pd.concat([sim_trajectories(act, cfg, mode), plant_trajectories(act, cfg, mode, seed=recorded["seed"])],
                      ignore_index=True)
    table.insert(0, "seed", recorded["seed"])
    table.insert(0, "method", recorded["method"])
    return table
