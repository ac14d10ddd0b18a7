"""A deployable policy: the SB3 actor exported to NumPy arrays (the robot's path) and TorchScript.

:func:`export_numpy_policy` writes the ``.npz`` file that :class:`guardrl.onboard.NumpyActor`
runs with NumPy alone, with the env and CBF parameters the policy was trained with: the robot
needs neither torch nor stable-baselines3. The TorchScript file stays for users who want it
(the pinned torch warns that ``torch.jit`` is deprecated).

The exported module maps a batch of 4-float observations (``env.observe``: goal and obstacle
in the robot's frame, metres, float32) to ``omega`` in rad/s, shape ``(n, 1)``: the
deterministic action, exactly what SB3's ``predict(obs, deterministic=True)`` returns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

__all__ = ["ExportedActor", "export_numpy_policy", "export_policy", "load_exported"]


class ExportedActor(nn.Module):
    """SB3's SAC actor at its deterministic output, rescaled to the action bounds."""

    def __init__(self, latent_pi: nn.Module, mu: nn.Module, low: np.ndarray, high: np.ndarray) -> None:
        super().__init__()
        self.latent_pi = latent_pi
        self.mu = mu
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        squashed = torch.tanh(self.mu(self.latent_pi(obs)))
        return self.low + 0.5 * (squashed + 1.0) * (self.high - self.low)


def export_policy(snapshot: str | Path, out: str | Path) -> Path:
    """Export a policy snapshot (SB3 ``SACPolicy.save``) to a TorchScript file."""
    import copy

    from guardrl.evaluate import load_policy

    policy = load_policy(snapshot)
    actor = policy.actor
    if getattr(actor, "use_sde", False):
        raise ValueError("exporting a gSDE actor is not supported")
    module = ExportedActor(copy.deepcopy(actor.latent_pi), copy.deepcopy(actor.mu),
                           policy.action_space.low, policy.action_space.high).eval()
    scripted = torch.jit.script(module)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    scripted.save(str(tmp))
    tmp.replace(out)
    return out


def export_numpy_policy(snapshot: str | Path, out: str | Path, env: Any, cbf: Any, **meta: Any) -> Path:
    """Export a policy snapshot to the ``.npz`` file of :class:`guardrl.onboard.NumpyActor`.

    ``env`` and ``cbf`` (an :class:`~guardrl.config.EnvConfig` and a :class:`~guardrl.cbf.CBFParams`)
    are the parameters the policy was trained with; ``meta`` (method, seed, ...) is stored beside them.
    """
    from guardrl.evaluate import load_policy
    from guardrl.onboard import NumpyActor, file_sha256, policy_meta

    policy = load_policy(snapshot)
    actor = policy.actor
    if getattr(actor, "use_sde", False):
        raise ValueError("exporting a gSDE actor is not supported")
    layers = [m for m in actor.latent_pi if isinstance(m, nn.Linear)] + [actor.mu]
    kinds = {type(m).__name__.lower() for m in actor.latent_pi if not isinstance(m, nn.Linear)}
    if not kinds <= {"relu", "tanh"} or len(kinds) > 1:
        raise ValueError(f"cannot export an actor with activations {sorted(kinds)}")
    weights = [m.weight.detach().cpu().numpy() for m in layers]
    biases = [m.bias.detach().cpu().numpy() for m in layers]
    extra = policy_meta(env, cbf, snapshot_sha256=file_sha256(snapshot), **meta)
    return NumpyActor(weights, biases, policy.action_space.low, policy.action_space.high,
                      kinds.pop() if kinds else "relu", extra).save(out)


def load_exported(path: str | Path):
    """Load an exported policy; returns ``act(obs: ndarray (n, 4)) -> ndarray (n, 1)`` on the CPU."""
    module = torch.jit.load(str(path), map_location="cpu").eval()

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return module(torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()

    return act
