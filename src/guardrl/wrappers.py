"""Gymnasium wrappers that apply the CBF to a :class:`~guardrl.env.UnicycleObstacleEnv`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from guardrl.cbf import Solver
from guardrl.env import make_env
from guardrl.methods import MethodSpec, beta, guard, spec

__all__ = ["CBFFilter", "Guardrail", "make_training_env"]


class Guardrail(gym.Wrapper):
    """One method's use of the CBF (see :mod:`guardrl.methods`), as a wrapper.

    Wraps an env made with ``control="twist"`` (the CBF sets ``v`` as well as ``omega``) and
    shows the agent the 1-D ``omega`` action space. Inside the zone ``h <= 0`` the applied
    action is ``w a_cbf + (1 - w) (v_des, omega_rl)`` with the method's weight ``w``; outside
    it, ``(v_des, omega_rl)``. The returned reward is the learner's (the env's plus any
    shaping); ``info["env_reward"]`` stays the env's own.

    ``info`` gains ``omega_rl`` (what the policy asked), ``v_cbf`` and ``omega_cbf`` (the QP's
    answer, or the policy's action where no QP was solved), ``cbf_active`` (whether the QP's
    action entered the applied one), ``zone`` (whether the step was taken from inside the
    zone), ``beta`` and ``shaping``; the env's ``v`` and ``omega`` are what was applied, as
    :func:`guardrl.methods.guard` decided.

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
        w = base.params.omega_max
        self.action_space = spaces.Box(-w, w, shape=(1,), dtype=np.float32)

    @property
    def beta(self) -> float:
        """CBF Decay's weight at the coming step (1.0 for runs without a length)."""
        return beta(self.steps_done, self.total_steps) if self.total_steps else 1.0

    def step(self, action):
        base = self.env.unwrapped
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if not np.isfinite(action[0]):
            raise ValueError(f"the action must be finite, got {action.tolist()!r}")
        b = self.beta
        g = guard(self.method, base.pose, base.obstacle, action[0], b, base.cbf, base.params, self.solver)
        obs, reward, terminated, truncated, info = self.env.step(np.array([g.v, g.omega], dtype=np.float32))
        shaping = float(g.shaping)
        self.steps_done += 1
        info.update(
            omega_rl=float(g.omega_rl), v_cbf=float(g.v_cbf), omega_cbf=float(g.omega_cbf),
            cbf_active=bool(g.cbf_active), zone=bool(g.zone), beta=b, shaping=shaping,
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

    The ``cbf_filter`` method's training wrapper, and the gymnasium face of the deployment
    filter ("w/ CBF") that :mod:`guardrl.rollout` and the robot's controller apply through the
    same :func:`guardrl.methods.guard`.
    """

    def __init__(self, env: gym.Env, solver: Solver = "closed_form") -> None:
        super().__init__(env, "cbf_filter", solver=solver)


def make_training_env(cfg, method: str) -> Guardrail:
    """The env one method trains in: the twist env under that method's :class:`Guardrail`."""
    return Guardrail(make_env(cfg.env, cfg.cbf, control="twist"), method, total_steps=cfg.train.total_steps)
