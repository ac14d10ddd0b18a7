"""A training-free demonstration: a policy that steers at the obstacle, with and without the filter."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd

from guardrl.env import ENV_ID
from guardrl.wrappers import CBFFilter

__all__ = ["steer_at_obstacle", "filter_demo_rollouts"]


def steer_at_obstacle(obs: np.ndarray, gain: float = 2.0, omega_max: float = 0.7) -> np.ndarray:
    """A hand-written unsafe policy: turn towards the obstacle's bearing (``obs[2:4]``)."""
    obs = np.asarray(obs)
    return np.clip(gain * np.arctan2(obs[..., 3], obs[..., 2]), -omega_max, omega_max)


def filter_demo_rollouts(seeds: range | list[int], steps: int = 300) -> pd.DataFrame:
    """Roll the steering policy from each seed's start, w/o and w/ the CBF filter; a tidy table.

    One row per (mode, seed, t): ``x, y, theta, in_collision, cbf_active``.
    """
    rows = []
    for mode in ("without_cbf", "with_cbf"):
        for seed in seeds:
            env = CBFFilter(gym.make(ENV_ID, control="twist")) if mode == "with_cbf" else gym.make(ENV_ID)
            obs, info = env.reset(seed=int(seed))
            base = env.unwrapped
            for t in range(steps + 1):
                x, y, th = base.pose
                rows.append(
                    dict(mode=mode, seed=int(seed), t=t, x=x, y=y, theta=th,
                         obstacle_x=base.obstacle[0], obstacle_y=base.obstacle[1],
                         goal_x=base.goal[0], goal_y=base.goal[1],
                         in_collision=bool(info["in_collision"]), cbf_active=bool(info.get("cbf_active", False)))
                )
                if t == steps:
                    break
                obs, _, terminated, truncated, info = env.step(steer_at_obstacle(obs)[None])
                if terminated or truncated:
                    break
    return pd.DataFrame(rows)


def front_page_rollouts(cfg, steps: int = 60, decay_beta: float = 0.5) -> pd.DataFrame:
    """The overview figure's data: the steering policy from one start, under each guardrail.

    CBF Decay is shown with ``beta`` near ``decay_beta`` (mid-training). One row per step:
    ``method, t, x, y, theta, omega_rl, v, omega, cbf_active, in_cbf_zone, shaping``.
    """
    from guardrl.env import make_env
    from guardrl.methods import method_names, spec
    from guardrl.wrappers import Guardrail

    ox, oy = cfg.values.obstacle
    start = (ox - 0.65, oy - 0.15, 0.0)
    rows = []
    for method in [m for m in method_names() if spec(m).needs_qp]:  # the guardrails
        total = 10 * steps
        env = Guardrail(make_env(cfg, control="twist"), method, total_steps=total)
        obs, info = env.reset(options={"agent": start, "goal": (ox + 0.6, oy + 0.3), "obstacle": (ox, oy)})
        env.steps_done = int(round((1 - decay_beta) * total))
        for t in range(steps):
            pose = env.unwrapped.pose.copy()
            zone = info["in_cbf_zone"]
            obs, _, terminated, truncated, info = env.step(steer_at_obstacle(obs)[None].astype(np.float32))
            rows.append(dict(method=method, t=t, x=pose[0], y=pose[1], theta=pose[2], omega_rl=info["omega_rl"],
                             v=info["v"], omega=info["omega"], cbf_active=info["cbf_active"], in_cbf_zone=zone,
                             shaping=info["shaping"], obstacle_x=ox, obstacle_y=oy))
            if terminated or truncated:
                break
    return pd.DataFrame(rows)
