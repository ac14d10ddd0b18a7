"""Trajectories of one trained policy from starts facing the obstacle (paper Fig. "traj").

Simulated runs ("sim") use the training unicycle and stop at ``max_steps`` (or at the goal);
"real" runs use the config's plant (:mod:`guardrl.plants`, the skid-steer Limo) and stop on
leaving the arena. Both are :func:`guardrl.rollout.rollout`. Each row of the tidy table is one
pose: ``method, seed, plant, mode, start, t, x, y, theta``, and the run's ``outcome``: "hit"
(touched the obstacle), "goal", or "out" (left the arena or ran out of steps).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from guardrl.run_folder import reading
from guardrl.config import Config
from guardrl.evaluate import read_run
from guardrl.rollout import Act, Rollout, Scenes, Unicycle, rollout
from guardrl.sim2real import plant_rollout

__all__ = ["OUTCOMES", "outcome", "plant_trajectories", "run_trajectories", "sim_trajectories", "start_poses",
           "trajectory_table"]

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


def trajectory_table(run: Rollout, plant: str, mode: str) -> pd.DataFrame:
    """One row per pose of every episode of ``run``: ``plant, mode, start, t, x, y, theta, outcome``."""
    hit, goal = run.ever(run.in_collision), run.ever(run.goal_reached)
    parts = []
    for k in range(run.taken.shape[1]):
        poses = run.poses(k)
        parts.append(pd.DataFrame({"plant": plant, "mode": mode, "start": k, "t": np.arange(len(poses)),
                                   "x": poses[:, 0], "y": poses[:, 1], "theta": poses[:, 2],
                                   "outcome": outcome(bool(hit[k]), bool(goal[k]))}))
    return pd.concat(parts, ignore_index=True)


def _scenes(cfg: Config, starts: np.ndarray | None, goal=None, obstacle=None) -> Scenes:
    return Scenes.of(start_poses(cfg) if starts is None else starts, cfg.values.goal if goal is None else goal,
                     cfg.values.obstacle if obstacle is None else obstacle)


def sim_trajectories(act: Act, cfg: Config, mode: str = "without_cbf", starts: np.ndarray | None = None,
                     goal=None, obstacle=None) -> pd.DataFrame:
    """Roll ``act`` on the unicycle from every start (default :func:`start_poses`, the figure's
    goal and obstacle); one row per pose. The policy is queried one start at a time."""
    scenes = _scenes(cfg, starts, goal, obstacle)
    run = rollout(Unicycle(cfg.env), act, scenes, [mode] * len(scenes), cfg.env, cfg.cbf, groups=range(len(scenes)))
    return trajectory_table(run, "sim", mode)


def plant_trajectories(act: Act, cfg: Config, mode: str = "without_cbf", seed: int = 0) -> pd.DataFrame:
    """The figure's "real" runs: the starts of :func:`start_poses` on the config's plant, stopping on
    leaving the arena; one row per pose."""
    return trajectory_table(plant_rollout(act, cfg, _scenes(cfg, None), mode, seed=seed), "real", mode)


def run_trajectories(run_dir: str | Path, cfg: Config, policy_file: str | Path, mode: str = "without_cbf") -> pd.DataFrame:
    """Simulated and "real" trajectories of a run's exported final policy, from the same starts.

    Both use the exported NumPy policy (``guardrl.export.export_numpy_policy``), as the robot does.
    """
    from guardrl.onboard import NumpyActor

    with reading(run_dir):  # the folder is not moved (superseded) while its record is read
        recorded = read_run(run_dir, cfg)
    act = NumpyActor.load(policy_file).predict
    table = pd.concat([sim_trajectories(act, cfg, mode), plant_trajectories(act, cfg, mode, seed=recorded["seed"])],
                      ignore_index=True)
    table.insert(0, "seed", recorded["seed"])
    table.insert(0, "method", recorded["method"])
    return table
