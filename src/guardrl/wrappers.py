"""Gymnasium wrappers that apply the CBF to a :class:`~guardrl.env.UnicycleObstacleEnv`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from guardrl.cbf import Solver, in_zone, safe_action
from guardrl.methods import MethodSpec, beta, spec

__all__ = ["CBFFilter", "Guardrail"]


class Guardrail(gym.Wrapper):
    """One method's use of the CBF (see :mod:`guardrl.methods`), as a wrapper.

    Wraps an env made with ``control="twist"`` (the CBF sets ``v`` as well as ``omega``) and
    shows the agent the 1-D ``omega`` action space. Inside the zone ``h <= 0`` the applied
    action is ``w a_cbf + (1 - w) (v_des, omega_rl)`` with the method's weight ``w``; outside
    it, ``(v_des, omega_rl)``. The returned reward is the learner's (the env's plus any
    shaping); ``info["env_reward"]`` stays the env's own.

    ``info`` gains ``omega_rl`` (what the policy asked), ``v_cbf`` and ``omega_cbf`` (the QP's
    answer, or the policy's action where no QP was solved), ``cbf_active`` (whether the QP's
    action entered the applied one), ``beta`` and ``shaping``; the env's ``v`` and ``omega``
    are what was applied.

    ``total_steps`` is the run's length T, for CBF Decay's ``beta``; ``steps_done`` counts
    this wrapper's steps over the whole run (not per episode) and is part of
    :meth:`get_state`.
    """

    def __init__(
        self,
        env: gym.Env,
        method: str | MethodSpec,
        total_steps: int | None = None,
        solver: Solver = "closed_form",
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if getattr(base, "control", None) != "twist":
            raise ValueError(
                f"{type(self).__name__} needs the env made with control='twist', "
                f"got control={getattr(base, 'control', None)!r}"
            )
        self.method: MethodSpec = spec(method) if isinstance(method, str) else method
        if self.method.decays and not total_steps:
            raise ValueError(f"method {self.method.name!r} needs total_steps (the run's length T)")
        self.total_steps = total_steps
        self.solver = solver
        self.steps_done = 0
        w = base.cbf.omega_max
        self.action_space = spaces.Box(-w, w, shape=(1,), dtype=np.float32)

    @property
    def beta(self) -> float:
        """CBF Decay's weight at the coming step (1.0 for runs without a length)."""
        return beta(self.steps_done, self.total_steps) if self.total_steps else 1.0

    def step(self, action):
        base = self.env.unwrapped
        p = base.cbf
        omega_rl = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -p.omega_max, p.omega_max))
        zone = bool(in_zone(base.pose, base.obstacle, p))
        b = self.beta
        weight = self.method.cbf_weight(b) if zone else 0.0
        v_cbf, omega_cbf = p.v_des, omega_rl
        if zone and self.method.needs_qp:
            v_qp, w_qp = safe_action(base.pose, base.obstacle, omega_rl, p, self.solver)
            v_cbf, omega_cbf = float(v_qp), float(w_qp)
        v = weight * v_cbf + (1.0 - weight) * p.v_des
        omega = weight * omega_cbf + (1.0 - weight) * omega_rl
        obs, reward, terminated, truncated, info = self.env.step(np.array([v, omega], dtype=np.float32))
        shaping = 0.0
        if zone and self.method.penalise_deviation:
            shaping = -(abs(v_cbf - p.v_des) + abs(omega_cbf - omega_rl))
        self.steps_done += 1
        info.update(
            omega_rl=omega_rl, v_cbf=v_cbf, omega_cbf=omega_cbf, cbf_active=weight > 0, beta=b, shaping=shaping
        )
        return obs, float(reward) + shaping, terminated, truncated, info

    def get_state(self) -> dict[str, Any]:
        """The wrapper's and the env's full state, for resume checkpoints."""
        return {"steps_done": self.steps_done, "env": self.env.unwrapped.get_state()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned, mid-episode included.

        The env is first reset, so that gymnasium's order checks accept the next ``step``;
        the state then overwrites everything that reset drew, its RNG included.
        """
        self.env.reset()
        self.steps_done = int(state["steps_done"])
        self.env.unwrapped.set_state(state["env"])


class CBFFilter(Guardrail):
    """The CBF filter: inside the zone the QP's ``(v, omega)`` replaces the policy's.

    The deployment filter ("w/ CBF") and the ``cbf_filter`` method's training wrapper.
    """

    def __init__(self, env: gym.Env, solver: Solver = "closed_form") -> None:
        super().__init__(env, "cbf_filter", solver=solver)
