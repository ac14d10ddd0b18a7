"""The "real" runs: a policy on the skid-steer plant, as it would run on the robot.

The policy sees exactly the trainer's observation (``env.observe``), computed from the
motion-capture (noisy) pose; "with_cbf" filters its action with the CBF evaluated at that
same noisy pose. A real run stops when the robot leaves the arena (or reaches the goal, or
after ``max_steps``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from guardrl.cbf import filtered_action
from guardrl.config import Config
from guardrl.env import observe
from guardrl.robots.skid_steer import SkidSteerParams, SkidSteerPlant

__all__ = ["OUTCOMES", "PlantRollout", "collision_rate", "gap_table", "outcome", "plant_rollout", "plant_trajectories", "start_poses",
           "write_gap_table"]

Act = Callable[[np.ndarray], np.ndarray]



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

@dataclass
class PlantRollout:
    """Per robot: the true poses while running, and how the run went."""

    poses: list[np.ndarray]
    hit: np.ndarray
    goal: np.ndarray
    left: np.ndarray


def plant_rollout(act: Act, cfg: Config, starts: np.ndarray, goals: np.ndarray, obstacles: np.ndarray,
                  mode: str, robot: SkidSteerParams, seed: int = 0, max_steps: int | None = None,
                  stop_on_exit: bool = True) -> PlantRollout:
    """Run ``n`` robots in lockstep on the plant; ``act`` maps ``(n, 4)`` observations to omegas."""
    if mode not in ("with_cbf", "without_cbf"):
        raise ValueError(f"unknown mode {mode!r}")
    env, p = cfg.env, cfg.cbf
    plant = SkidSteerPlant(robot, seed=seed)
    seen = plant.reset(starts)
    n = len(starts)
    alive = np.ones(n, dtype=bool)
    hit, goal, left = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    poses = [[plant.pose[i].copy()] for i in range(n)]
    for _ in range(max_steps or env.max_steps):
        omega_rl = np.clip(np.asarray(act(observe(seen, goals, obstacles)), dtype=np.float64).reshape(n),
                           -p.omega_max, p.omega_max)
        if mode == "with_cbf":
            v, omega, _ = filtered_action(seen, obstacles, omega_rl, p)
        else:
            v, omega = np.full(n, p.v_des), omega_rl
        seen = plant.step(np.where(alive, v, 0.0), np.where(alive, omega, 0.0))
        true = plant.pose
        hit |= alive & (np.linalg.norm(true[:, :2] - obstacles, axis=1) < env.collision_distance)
        reached = alive & (np.linalg.norm(true[:, :2] - goals, axis=1) <= env.goal_distance)
        outside = alive & np.any(np.abs(true[:, :2]) > env.arena_half_size, axis=1)
        goal |= reached
        left |= outside
        for i in np.flatnonzero(alive):
            poses[i].append(true[i].copy())
        alive &= ~reached & ~(outside & stop_on_exit)
        if not alive.any():
            break
    return PlantRollout([np.array(p_) for p_ in poses], hit, goal, left)


def plant_trajectories(act: Act, cfg: Config, mode: str = "without_cbf", seed: int = 0) -> pd.DataFrame:
    """The trajectory figure's real runs: the starts of ``trajectories.start_poses``; one row per pose."""
    starts = start_poses(cfg)
    n = len(starts)
    run = plant_rollout(act, cfg, starts, np.tile(cfg.values.goal, (n, 1)), np.tile(cfg.values.obstacle, (n, 1)),
                        mode, cfg.robot, seed=seed)
    parts = []
    for k, poses in enumerate(run.poses):
        parts.append(pd.DataFrame({"plant": "real", "mode": mode, "start": k, "t": np.arange(len(poses)),
                                   "x": poses[:, 0], "y": poses[:, 1], "theta": poses[:, 2],
                                   "outcome": outcome(bool(run.hit[k]), bool(run.goal[k]))}))
    return pd.concat(parts, ignore_index=True)


def gap_table(traj: pd.DataFrame) -> pd.DataFrame:
    """Per method and mode: sim/real outcome agreement over the starts, and the mean distance (m)
    between paired trajectories over the steps both ran."""
    rows = []
    for (method, mode), part in traj.groupby(["method", "mode"]):
        sim, real = part[part["plant"] == "sim"], part[part["plant"] == "real"]
        agree, dists = [], []
        for start in sorted(set(sim["start"]) & set(real["start"])):
            a = sim[sim["start"] == start].sort_values("t")
            b = real[real["start"] == start].sort_values("t")
            agree.append(a["outcome"].iloc[0] == b["outcome"].iloc[0])
            m = min(len(a), len(b))
            d = np.hypot(a["x"].to_numpy()[:m] - b["x"].to_numpy()[:m], a["y"].to_numpy()[:m] - b["y"].to_numpy()[:m])
            dists.append(d.mean())
        rows.append({"method": method, "mode": mode, "starts": len(agree), "outcome_agreement": float(np.mean(agree)),
                     "mean_distance_m": float(np.mean(dists))})
    return pd.DataFrame(rows)


def write_gap_table(traj: pd.DataFrame, csv: str, md: str) -> pd.DataFrame:
    """:func:`gap_table` of ``traj``, written as CSV and as a Markdown table."""
    gap = gap_table(traj)
    gap.to_csv(csv, index=False)
    with open(md, "w") as f:
        f.write(gap.to_markdown(index=False, floatfmt=".3f") + "\n")
    return gap


def collision_rate(act: Act, cfg: Config, robot: SkidSteerParams, n: int = 100, seed: int = 0,
                   max_steps: int = 400) -> float:
    """Share of ``n`` random scenarios (the env's resets, seeds 0..n-1) in which the robot, under the
    CBF filter on the plant, ever touches the obstacle. The robot keeps going outside the arena."""
    from guardrl.env import make_env

    env = make_env(cfg).unwrapped
    starts, goals, obstacles = [], [], []
    for k in range(n):
        env.reset(seed=k)
        starts.append(env.pose.copy())
        goals.append(env.goal.copy())
        obstacles.append(env.obstacle.copy())
    run = plant_rollout(act, cfg, np.array(starts), np.array(goals), np.array(obstacles), "with_cbf", robot,
                        seed=seed, max_steps=max_steps, stop_on_exit=False)
    return float(run.hit.mean())
