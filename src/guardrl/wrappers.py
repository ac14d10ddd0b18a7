"""Gymnasium wrappers that apply the CBF to a :class:`~guardrl.env.UnicycleObstacleEnv`."""

from __future__ import annotations

import logging
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from guardrl.cbf import Solver, filtered_action

__all__ = ["CBFFilter"]

logger = logging.getLogger(__name__)


class CBFFilter(gym.Wrapper):
    """The CBF filter: inside the zone ``h <= 0`` the QP's ``(v, omega)`` replaces the policy's.

    Wraps an env made with ``control="twist"`` (it sets ``v`` as well as ``omega``) and shows
    the agent the plain 1-D ``omega`` action space. Outside the zone the applied action is
    ``(v_des, omega_rl)``. ``info`` gains ``omega_rl`` (what the policy asked) and ``cbf_active``
    (whether the QP acted), beside the env's own ``v`` and ``omega`` (what was applied).
    """

    def __init__(self, env: gym.Env, solver: Solver = "closed_form") -> None:
        super().__init__(env)
        base = env.unwrapped
        if getattr(base, "control", None) != "twist":
            raise ValueError(
                "CBFFilter needs the env made with control='twist', "
                f"got control={getattr(base, 'control', None)!r}"
            )
        self.solver = solver
        w = base.cbf.omega_max
        self.action_space = spaces.Box(-w, w, shape=(1,), dtype=np.float32)

    def step(self, action):
        base = self.env.unwrapped
        omega_rl = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        v, omega, active = filtered_action(base.pose, base.obstacle, omega_rl, base.cbf, self.solver)
        twist = np.array([v, omega], dtype=np.float32)
        obs, reward, terminated, truncated, info = self.env.step(twist)
        info.update(omega_rl=omega_rl, cbf_active=bool(active))
        return obs, reward, terminated, truncated, info

    def reset(self, **kwargs: Any):
        return self.env.reset(**kwargs)
