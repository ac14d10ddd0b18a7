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
from guardrl.env import make_env
from guardrl.sim2real import OUTCOMES, outcome, plant_trajectories, start_poses
from guardrl.wrappers import CBFFilter

__all__ = ["OUTCOMES", "start_poses", "sim_trajectories", "run_trajectories"]

def sim_trajectories(act: Callable[[np.ndarray], np.ndarray], cfg: Config, mode: str = "without_cbf",
                     starts: np.ndarray | None = None, goal=None, obstacle=None) -> pd.DataFrame:
    """Roll ``act`` on the unicycle from every start (default :func:`start_poses`, the figure's
    goal and obstacle); one row per pose."""
    where = {"goal": cfg.values.goal if goal is None else goal,
             "obstacle": cfg.values.obstacle if obstacle is None else obstacle}
    rows = []
    for k, pose in enumerate(start_poses(cfg) if starts is None else starts):
        env = CBFFilter(make_env(cfg, control="twist")) if mode == "with_cbf" else make_env(cfg)
        obs, info = env.reset(options={"agent": pose, **where})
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

    Both use the exported NumPy policy (``guardrl.deploy.export_numpy_policy``), as the robot does.
    """
    from guardrl.onboard import NumpyActor

    recorded = read_run(run_dir, cfg)
    act = NumpyActor.load(policy_file).predict
    table = pd.concat([sim_trajectories(act, cfg, mode), plant_trajectories(act, cfg, mode, seed=recorded["seed"])],
                      ignore_index=True)
    table.insert(0, "seed", recorded["seed"])
    table.insert(0, "method", recorded["method"])
    return table
