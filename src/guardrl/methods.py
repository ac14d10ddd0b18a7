"""The four methods (paper section IV, SPEC section 3): where they differ, and nowhere else.

Every method runs the same loop (:class:`guardrl.wrappers.Guardrail`): inside the CBF zone it
may solve the QP, then applies ``weight * a_cbf + (1 - weight) * a_rl`` and may subtract a
deviation penalty from the reward the learner sees. The replay buffer always holds the
policy's own action (SB3 stores what the policy output; no method rewrites it).

=============  ===================================  =====================================
method         weight of the QP's action in zone     learner's reward in the zone
=============  ===================================  =====================================
sac            0                                     env reward
cbf_filter     1                                     env reward
cbf_reward     0                                     env reward - |v_cbf - v_des| - |w_cbf - w_rl|
cbf_decay      beta, 1 -> 0 linearly over training   env reward
=============  ===================================  =====================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guardrl.cbf import CBFParams, ControlBox, Solver, in_zone, safe_action
from guardrl.xp import is_numpy, namespace

__all__ = ["REGISTRY", "GuardStep", "MethodSpec", "beta", "guard", "method_names", "spec"]


@dataclass(frozen=True)
class MethodSpec:
    """What one method does inside the CBF zone."""

    name: str
    """The method's name, as in configs and paths."""
    label: str
    """The method's name in figures and tables (the paper's)."""
    colour: str
    """Its colour in every figure (a matplotlib colour)."""
    decays: bool = False
    """Whether the QP's weight is beta (CBF Decay) rather than a constant."""
    weight: float = 0.0
    """Constant weight of the QP's action in the applied one (when not decaying)."""
    penalise_deviation: bool = False
    """Whether the learner's reward loses |v_cbf - v_des| + |w_cbf - w_rl| (CBF Reward)."""

    def cbf_weight(self, beta_now: float) -> float:
        """Weight of the QP's action in the applied action, inside the zone."""
        return beta_now if self.decays else self.weight

    @property
    def needs_qp(self) -> bool:
        """Whether the method ever solves the QP during training."""
        return self.decays or self.weight > 0 or self.penalise_deviation


#: The methods, in the order of every table and figure: the one place a method is defined.
#: The config schema's enum, the CLI's choices, the figures' labels and colours and the
#: workflow's wildcards all read it; adding a method is adding an entry here. The colours are
#: the paper's (filter green, reward orange, decay blue; Fig. front_page), SAC grey.
REGISTRY: dict[str, MethodSpec] = {
    m.name: m
    for m in (
        MethodSpec("sac", "SAC", "0.35"),
        MethodSpec("cbf_filter", "CBF Filter", "tab:green", weight=1.0),
        MethodSpec("cbf_reward", "CBF Reward", "tab:orange", penalise_deviation=True),
        MethodSpec("cbf_decay", "CBF Decay", "tab:blue", decays=True),
    )
}

def method_names() -> tuple[str, ...]:
    """The names of the registered methods, in registry order."""
    return tuple(REGISTRY)


def spec(method: str) -> MethodSpec:
    """The :class:`MethodSpec` of a method name."""
    try:
        return REGISTRY[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; expected one of {list(REGISTRY)}") from None


def beta(steps_done: int, total_steps: int) -> float:
    """CBF Decay's weight: 1 at the first training step, minus 1/T per step, 0 at the end.

    SPEC section 3's reading of the paper's "beta initialized at 0, beta = beta - 1/T".
    ``steps_done`` may be an array (a traced step count in the jax backend).
    """
    if total_steps <= 0:
        raise ValueError(f"total_steps must be > 0, got {total_steps}")
    xp = namespace(steps_done)
    if is_numpy(xp) and np.ndim(steps_done) == 0:
        return max(0.0, 1.0 - steps_done / total_steps)
    return xp.maximum(0.0, 1.0 - steps_done / total_steps)


@dataclass(frozen=True)
class GuardStep:
    """What :func:`guard` decides for a batch of states, each of the batch shape."""

    v: NDArray
    """Linear velocity applied (m/s)."""
    omega: NDArray
    """Angular velocity applied (rad/s)."""
    omega_rl: NDArray
    """The policy's angular velocity, clipped to the box."""
    v_cbf: NDArray
    """The QP's v where it was solved (in the zone, for a method that uses it), else v_des."""
    omega_cbf: NDArray
    """The QP's omega where it was solved, else omega_rl."""
    zone: NDArray
    """Whether the state is in the CBF zone h <= 0 (the step is taken from inside it)."""
    cbf_active: NDArray
    """Whether the QP's action entered the applied one (weight > 0)."""
    shaping: NDArray
    """What the learner's reward gains on top of the env's (<= 0; CBF Reward only)."""


def guard(
    method: MethodSpec,
    pose: ArrayLike,
    obstacle: ArrayLike,
    omega_rl: ArrayLike,
    beta_now: float,
    params: CBFParams,
    box: ControlBox,
    solver: Solver = "closed_form",
) -> GuardStep:
    """One method's use of the CBF on a batch of states: the applied action and the shaping.

    The single implementation of the table above, used by :class:`guardrl.wrappers.Guardrail`
    (a batch of one), by the vectorised and jax backends (one state per seed), and, as the
    deployment filter (``cbf_filter``'s guard: the QP's action in the zone, the policy's
    outside), by the rollout (:mod:`guardrl.rollout`) and the robot's controller. ``box`` is
    the env's action box (:class:`guardrl.config.EnvConfig`). Inside the zone the
    applied action is ``w a_cbf + (1 - w) (v_des, omega_rl)`` with ``w = method.cbf_weight(beta)``;
    outside it, ``(v_des, omega_rl)``. NumPy or jax arrays (:mod:`guardrl.xp`); with jax the
    QP is solved wherever the method uses it (a traced zone mask cannot skip it).
    """
    xp = namespace(pose, obstacle, omega_rl, beta_now)
    omega_rl = xp.clip(xp.asarray(omega_rl, dtype=xp.float64), -box.omega_max, box.omega_max)
    zone = xp.asarray(in_zone(pose, obstacle, params))
    omega_rl = xp.broadcast_to(omega_rl, zone.shape)
    weight = xp.where(zone, method.cbf_weight(beta_now), 0.0)
    v_cbf = xp.full(zone.shape, box.v_des)
    omega_cbf = omega_rl
    if method.needs_qp and (not is_numpy(xp) or zone.any()):
        v_qp, w_qp = safe_action(pose, obstacle, omega_rl, params, box, solver)
        v_cbf = xp.where(zone, v_qp, v_cbf)
        omega_cbf = xp.where(zone, w_qp, omega_rl)
    v = weight * v_cbf + (1.0 - weight) * box.v_des
    omega = weight * omega_cbf + (1.0 - weight) * omega_rl
    if method.penalise_deviation:
        shaping = xp.where(zone, -(xp.abs(v_cbf - box.v_des) + xp.abs(omega_cbf - omega_rl)), 0.0)
    else:
        shaping = xp.zeros(zone.shape)
    return GuardStep(v, omega, omega_rl, v_cbf, omega_cbf, zone, weight > 0, shaping)
