"""What the training backends share: the learner interface, the per-episode training log, and
the SB3 policy that the stacked backends (vectorized, jax) start from and write snapshots as."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from guardrl.config import Config, ConfigError

__all__ = ["Backend", "EpisodeStats", "LOG_SQRT_2PI", "Learner", "TANH_EPS", "TRAIN_LOG_COLUMNS", "policy_spaces",
           "require_device", "sb3_initial_states", "sb3_policy"]

#: SB3's squashed Gaussian adds this inside the log of the tanh correction (its ``TanhBijector``
#: epsilon); the stacked backends' log-probabilities use it, and log(sqrt(2 pi)) of the Gaussian.
TANH_EPS = 1e-6
LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))

#: Columns of a run's ``train_log.csv``, one row per finished training episode.
TRAIN_LOG_COLUMNS = (
    "step", "return", "shaped_return", "length", "goal_reached", "collision_steps", "zone_steps", "beta",
)


def require_device(backend: str, device: str) -> None:
    """Refuse (:class:`ConfigError`) a ``train.device`` this machine lacks for ``backend``, before
    any run folder is made: torch's CUDA or MPS for sb3 and vectorized, jax's GPUs for jax."""
    if device == "cpu":
        return
    index = int(device.split(":")[1]) if ":" in device else 0
    from guardrl.backends import backend_spec

    if backend_spec(backend).framework == "jax":
        import jax

        try:
            count = len(jax.devices("gpu")) if device.startswith("cuda") else 0
        except RuntimeError:
            count = 0
        what = "jax sees no GPU (a CUDA build of jaxlib is needed: docs/internals.md, 'The jax backend')"
    else:
        import torch

        if device == "mps":
            count = int(torch.backends.mps.is_available())
        else:
            count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        what = f"torch sees {count} {'MPS' if device == 'mps' else 'CUDA'} device(s)"
    if index >= count:
        raise ConfigError(f"train.device {device!r} is not on this machine: {what}; use train.device: cpu")


class Learner(Protocol):
    """One process's training of one method on one or more seeds, in lockstep."""

    seeds: list[int]
    """The seeds it trains, in order (index k below)."""

    @property
    def num_timesteps(self) -> int:
        """Environment steps done so far by each seed."""

    def learn(self, until: int, bar: Any = None) -> list[list[dict[str, Any]]]:
        """Train every seed up to ``until`` env steps; per seed, the episodes finished meanwhile."""

    def save_snapshot(self, k: int, path: Path) -> None:
        """Write seed ``k``'s policy as an SB3 ``SACPolicy`` file (actor, critics, targets)."""

    def save_checkpoint(self, k: int, folder: Path) -> None:
        """Write seed ``k``'s full resume state into the (empty, existing) ``folder``."""


class Backend(Learner, Protocol):
    """A learner class: how it is built from nothing or from checkpoints (how many seeds one
    trains at once is its :class:`~guardrl.backends.BackendSpec`'s ``max_seeds``)."""

    @classmethod
    def build(cls, cfg: Config, method: str, seeds: list[int]) -> "Learner":
        """A fresh learner (step 0)."""

    @classmethod
    def load(cls, cfg: Config, method: str, seeds: list[int], folders: list[Path]) -> "Learner":
        """A learner resumed from each seed's checkpoint folder (all at the same step)."""


class EpisodeStats:
    """Running per-episode sums of N envs; finished episodes become ``train_log.csv`` rows."""

    _FIELDS = ("return", "shaped_return", "length", "collision_steps", "zone_steps")

    def __init__(self, n: int) -> None:
        self.sums = {f: np.zeros(n) for f in self._FIELDS}

    def update(self, step: int, env_reward: NDArray, learner_reward: NDArray, collision: NDArray, zone: NDArray,
               goal: NDArray, done: NDArray, beta: float) -> list[list[dict[str, Any]]]:
        """Add one step of every env (``step``: the env steps done after it); per env, the finished rows."""
        s = self.sums
        goal, done = np.atleast_1d(goal), np.atleast_1d(done)
        s["return"] += env_reward
        s["shaped_return"] += learner_reward
        s["length"] += 1
        s["collision_steps"] += collision
        s["zone_steps"] += zone
        rows: list[list[dict[str, Any]]] = [[] for _ in range(len(done))]
        for k in np.flatnonzero(done):
            rows[k].append({
                "step": int(step), "return": float(s["return"][k]), "shaped_return": float(s["shaped_return"][k]),
                "length": int(s["length"][k]), "goal_reached": bool(goal[k]),
                "collision_steps": int(s["collision_steps"][k]), "zone_steps": int(s["zone_steps"][k]),
                "beta": float(beta),
            })
            for f in self._FIELDS:
                s[f][k] = 0.0
        return rows

    def get_state(self, k: int) -> dict[str, float]:
        """Env ``k``'s running sums (JSON-ready)."""
        return {f: float(v[k]) for f, v in self.sums.items()}

    def set_state(self, k: int, state: dict[str, float]) -> None:
        """Restore what :meth:`get_state` returned."""
        for f in self._FIELDS:
            self.sums[f][k] = state[f]


# -- the SB3 policy of a config: spaces, initial weights, the snapshot template ---------------


def policy_spaces(cfg: Config):
    """``(observation_space, action_space)`` of the learner: the env's observation Box and
    :class:`~guardrl.wrappers.Guardrail`'s action Box, the policy's omega in ``[-omega_max, omega_max]``."""
    from gymnasium import spaces

    e = cfg.env
    return (spaces.Box(-e.obs_bound, e.obs_bound, shape=(4,), dtype=np.float32),
            spaces.Box(-e.omega_max, e.omega_max, shape=(1,), dtype=np.float32))


def sb3_policy(cfg: Config):
    """A fresh SB3 ``SACPolicy`` of the config's spaces and network sizes (weights from torch's RNG)."""
    from stable_baselines3.sac.policies import SACPolicy

    obs_space, act_space = policy_spaces(cfg)
    return SACPolicy(obs_space, act_space, lambda _: cfg.sac.learning_rate, net_arch=list(cfg.sac.net_arch))


def sb3_initial_states(cfg: Config, seeds: list[int]) -> list[dict[str, Any]]:
    """Per seed, the ``SACPolicy`` state dict that ``SAC(seed=s)`` starts from (SB3 seeds torch, then builds it)."""
    import torch

    states = []
    for seed in seeds:
        with torch.random.fork_rng():
            torch.manual_seed(int(seed))
            states.append(sb3_policy(cfg).state_dict())
    return states
