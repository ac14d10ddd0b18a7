"""The reference backend: stable-baselines3's SAC, one seed per process, resumable weight for weight.

Training advances in chunks of ``model.learn`` that end exactly at each snapshot step, so at
a chunk's end every transition is stored and every gradient step taken. A resume checkpoint
holds SB3's model (weights, optimisers, entropy coefficient, counters), its replay buffer, and
what SB3 does not save: the last observation, the env's mid-episode state and RNG, the
wrapper's step count (CBF Decay's beta), the action space's RNG, the global python/numpy/torch
RNGs and the training log's running episode sums. A run loaded from it goes on as if never
stopped.
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import DummyVecEnv

from guardrl.backends.common import EpisodeStats
from guardrl.run_folder import load_state, save_policy, save_state
from guardrl.config import Config
from guardrl.wrappers import Guardrail, make_training_env

__all__ = ["SB3Learner"]


class _Progress(BaseCallback):
    """Advances one progress bar that spans every ``learn`` chunk of a run."""

    def __init__(self, bar: Any) -> None:
        super().__init__()
        self.bar = bar

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(1)
        return True


class _EpisodeLog(BaseCallback):
    """Feeds every step's ``info`` (the :class:`Guardrail`'s) to the run's :class:`EpisodeStats`."""

    def __init__(self, stats: EpisodeStats) -> None:
        super().__init__()
        self.stats = stats
        self.rows: list[dict[str, Any]] = []

    def _on_step(self) -> bool:
        info, done = self.locals["infos"][0], self.locals["dones"][0]
        self.rows += self.stats.update(
            self.num_timesteps, info["env_reward"], float(self.locals["rewards"][0]), info["in_collision"],
            info["zone"], info["goal_reached"], np.array([done]), info["beta"],
        )[0]
        return True


def _new_model(cfg: Config, venv: DummyVecEnv, seed: int) -> SAC:
    s = cfg.sac
    return SAC(
        "MlpPolicy",
        venv,
        learning_rate=s.learning_rate,
        buffer_size=s.buffer_size,
        learning_starts=s.learning_starts,
        batch_size=s.batch_size,
        tau=s.tau,
        gamma=s.gamma,
        train_freq=s.train_freq,
        gradient_steps=s.gradient_steps,
        ent_coef=s.ent_coef,
        policy_kwargs={"net_arch": list(s.net_arch)},
        seed=seed,
        device=cfg.train.device,
        verbose=0,
    )


class SB3Learner:
    """One seed on stable-baselines3's SAC (see :class:`guardrl.backends.common.Learner`)."""


    def __init__(self, seed: int, model: SAC, wrapper: Guardrail, stats: EpisodeStats) -> None:
        self.seeds = [seed]
        self.model, self.wrapper, self.stats = model, wrapper, stats

    @classmethod
    def build(cls, cfg: Config, method: str, seeds: list[int]) -> "SB3Learner":
        (seed,) = seeds
        torch.set_num_threads(cfg.sac.torch_threads)
        wrapper = make_training_env(cfg, method)
        return cls(seed, _new_model(cfg, DummyVecEnv([lambda: wrapper]), seed), wrapper, EpisodeStats(1))

    @classmethod
    def load(cls, cfg: Config, method: str, seeds: list[int], folders: list[Path]) -> "SB3Learner":
        (seed,), (folder,) = seeds, folders
        torch.set_num_threads(cfg.sac.torch_threads)
        wrapper = make_training_env(cfg, method)
        venv = DummyVecEnv([lambda: wrapper])
        model = SAC.load(folder / "model.zip", env=venv, device=cfg.train.device)
        model.load_replay_buffer(folder / "replay_buffer.pkl")
        state = load_state(folder, "state")
        # SB3's load re-seeds everything from the run's seed and asks the VecEnv to reset with
        # it at the next episode end; both would fork the run from the uninterrupted one.
        venv._reset_seeds()
        venv._reset_options()
        model._last_obs = state["last_obs"]
        model._last_original_obs = state["last_original_obs"]
        model._last_episode_starts = state["last_episode_starts"]
        wrapper.set_state(state["wrapper"])
        model.action_space.np_random.bit_generator.state = state["action_space_rng"]
        version, internal, gauss = state["python_rng"]
        random.setstate((version, tuple(internal), gauss))
        np.random.set_state(tuple(state["numpy_rng"]))
        torch.set_rng_state(torch.from_numpy(state["torch_rng"]))
        stats = EpisodeStats(1)
        stats.set_state(0, state["episode_stats"])
        assert model.num_timesteps == state["num_timesteps"]
        return cls(seed, model, wrapper, stats)

    @property
    def num_timesteps(self) -> int:
        return self.model.num_timesteps

    def learn(self, until: int, bar: Any = None) -> list[list[dict[str, Any]]]:
        log = _EpisodeLog(self.stats)
        self.model.learn(until - self.model.num_timesteps, reset_num_timesteps=False,
                         callback=CallbackList([_Progress(bar), log]), progress_bar=False)
        return [log.rows]

    def save_snapshot(self, k: int, path: Path) -> None:
        save_policy(self.model.policy, path)

    def save_checkpoint(self, k: int, folder: Path) -> None:
        model = self.model
        model.save(folder / "model.zip")
        model.save_replay_buffer(folder / "replay_buffer.pkl")
        state = {
            "num_timesteps": model.num_timesteps,
            "last_obs": model._last_obs,
            "last_original_obs": model._last_original_obs,
            "last_episode_starts": model._last_episode_starts,
            "wrapper": self.wrapper.get_state(),
            "action_space_rng": model.action_space.np_random.bit_generator.state,
            "python_rng": random.getstate(),
            "numpy_rng": np.random.get_state(),
            "torch_rng": torch.get_rng_state(),
            "episode_stats": self.stats.get_state(0),
        }
        save_state(folder, "state", state)
