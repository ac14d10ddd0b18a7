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

__all__ = ["METHODS", "MethodSpec", "beta", "spec"]

METHODS = ("sac", "cbf_filter", "cbf_reward", "cbf_decay")


@dataclass(frozen=True)
class MethodSpec:
    """What one method does inside the CBF zone."""

    name: str
    """The method's name, as in configs and paths."""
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


_SPECS = {
    "sac": MethodSpec("sac"),
    "cbf_filter": MethodSpec("cbf_filter", weight=1.0),
    "cbf_reward": MethodSpec("cbf_reward", penalise_deviation=True),
    "cbf_decay": MethodSpec("cbf_decay", decays=True),
}


def spec(method: str) -> MethodSpec:
    """The :class:`MethodSpec` of a method name."""
    try:
        return _SPECS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; expected one of {list(METHODS)}") from None


def beta(steps_done: int, total_steps: int) -> float:
    """CBF Decay's weight: 1 at the first training step, minus 1/T per step, 0 at the end.

    SPEC section 3's reading of the paper's "beta initialized at 0, beta = beta - 1/T".
    """
    if total_steps <= 0:
        raise ValueError(f"total_steps must be > 0, got {total_steps}")
    return max(0.0, 1.0 - steps_done / total_steps)
