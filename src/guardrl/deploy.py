"""A deployable policy: the SB3 actor exported to TorchScript, runnable without stable-baselines3.

The exported module maps a batch of 4-float observations (``env.observe``: goal and obstacle
in the robot's frame, metres, float32) to ``omega`` in rad/s, shape ``(n, 1)``: the
deterministic action, exactly what SB3's ``predict(obs, deterministic=True)`` returns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

__all__ = ["ExportedActor", "export_policy", "load_exported"]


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


def load_exported(path: str | Path):
    """Load an exported policy; returns ``act(obs: ndarray (n, 4)) -> ndarray (n, 1)`` on the CPU."""
    module = torch.jit.load(str(path), map_location="cpu").eval()

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return module(torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()

    return act
