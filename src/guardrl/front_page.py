"""The front page and ``guardrl demo``, with no training: a policy that steers at the obstacle,
under each guardrail (the front page's table) and with and without the filter (the demo's).

Both tables are :func:`guardrl.rollout.rollout` on the unicycle.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from guardrl.cbf import CBFParams
from guardrl.config import EnvConfig
from guardrl.env import events
from guardrl.methods import beta, method_names, spec
from guardrl.rollout import MODES, Scenes, Unicycle, rollout

__all__ = ["filter_demo_rollouts", "front_page_rollouts", "steer_at_obstacle"]


def steer_at_obstacle(obs: np.ndarray, gain: float = 2.0, omega_max: float = EnvConfig.omega_max) -> np.ndarray:
    """A hand-written unsafe policy: turn towards the obstacle's bearing (``obs[..., 2:4]``)."""
    obs = np.asarray(obs)
    return np.clip(gain * np.arctan2(obs[..., 3], obs[..., 2]), -omega_max, omega_max)


def filter_demo_rollouts(seeds: range | list[int], steps: int = 300, env: EnvConfig = EnvConfig(),
                         cbf: CBFParams = CBFParams()) -> pd.DataFrame:
    """Roll the steering policy from each seed's start (the env's ``reset(seed)``), w/o and w/ the
    CBF filter; a tidy table.

    One row per (mode, seed, t), the state before step ``t`` (an episode that ends shows the
    states before its steps): ``x, y, theta``, the scene, ``in_collision`` and ``cbf_active``
    (whether the step into this state was the QP's).
    """
    seeds = [int(s) for s in seeds]
    scenes = Scenes.drawn(env, cbf, seeds).repeat(2)
    modes = [m for m in ("without_cbf", "with_cbf") for _ in seeds]
    run = rollout(Unicycle(env), steer_at_obstacle, scenes, modes, env, cbf, max_steps=min(steps, env.max_steps),
                  groups=range(len(modes)))
    at_start = events(env, cbf, scenes.starts, scenes.goals, scenes.obstacles)
    in_collision = np.vstack([at_start["in_collision"], run.in_collision])
    cbf_active = np.vstack([np.zeros(len(modes), bool), run.cbf_active])
    ended = run.ever(run.goal_reached) | (run.length >= env.max_steps)
    rows = []
    for k, mode in enumerate(modes):
        for t in range(int(run.length[k]) + (0 if ended[k] else 1)):
            x, y, th = run.pose[t, k]
            rows.append(dict(mode=mode, seed=seeds[k % len(seeds)], t=t, x=x, y=y, theta=th,
                             obstacle_x=scenes.obstacles[k, 0], obstacle_y=scenes.obstacles[k, 1],
                             goal_x=scenes.goals[k, 0], goal_y=scenes.goals[k, 1],
                             in_collision=bool(in_collision[t, k]), cbf_active=bool(cbf_active[t, k])))
    return pd.DataFrame(rows)


def front_page_rollouts(cfg, steps: int = 60, decay_beta: float = 0.5) -> pd.DataFrame:
    """The overview figure's data: the steering policy from one start, under each guardrail.

    CBF Decay is shown with ``beta`` near ``decay_beta`` (mid-training: from ``decay_beta`` down
    by 1/600 a step, as in a run of ``10 * steps`` steps). One row per step: ``method, t, x, y,
    theta, omega_rl, v, omega, cbf_active, in_cbf_zone, shaping``.
    """
    ox, oy = cfg.values.obstacle
    scenes = Scenes.of([(ox - 0.65, oy - 0.15, 0.0)], (ox + 0.6, oy + 0.3), (ox, oy))
    total = 10 * steps
    done = int(round((1 - decay_beta) * total))
    parts = []
    for method in [m for m in method_names() if spec(m).needs_qp]:  # the guardrails
        run = rollout(Unicycle(cfg.env), lambda obs: steer_at_obstacle(obs).astype(np.float32), scenes, [MODES[0]],
                      cfg.env, cfg.cbf, method=method, beta=lambda t: beta(done + t, total), max_steps=steps)
        n = int(run.length[0])
        pose = run.pose[:n, 0]
        parts.append(pd.DataFrame(dict(method=method, t=np.arange(n), x=pose[:, 0], y=pose[:, 1], theta=pose[:, 2],
                                       omega_rl=run.omega_rl[:n, 0], v=run.v[:n, 0], omega=run.omega[:n, 0],
                                       cbf_active=run.cbf_active[:n, 0], in_cbf_zone=run.zone[:n, 0],
                                       shaping=run.shaping[:n, 0], obstacle_x=ox, obstacle_y=oy)))
    return pd.concat(parts, ignore_index=True)
