"""Training of one (method, seed) with stable-baselines3's SAC, resumable weight for weight.

The run advances in chunks of ``model.learn`` that end exactly at each snapshot step, so at a
chunk's end every transition is stored and every gradient step taken. There the run writes
the policy snapshot and, every ``checkpoint_every`` steps, a full resume checkpoint: SB3's
model (weights, optimisers, entropy coefficient, counters), its replay buffer, and what SB3
does not save: the last observation, the env's mid-episode state and RNG, the wrapper's step
count (CBF Decay's beta), the action space's RNG and the global python/numpy/torch RNGs.
A run started again after a kill loads that checkpoint and goes on as if never stopped.
"""

from __future__ import annotations

import logging
import pickle
import random
import shutil
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from guardrl.checkpoints import latest_checkpoint, open_run, replace_dir, snapshot_path
from guardrl.config import Config
from guardrl.env import ENV_ID
from guardrl.wrappers import Guardrail

__all__ = ["make_env", "make_training_env", "train"]

logger = logging.getLogger(__name__)


def make_env(cfg: Config, control: str = "omega", **kwargs: Any) -> gym.Env:
    """The registered env with the config's constants."""
    return gym.make(ENV_ID, cbf=cfg.cbf, control=control, **asdict(cfg.env), **kwargs)


def make_training_env(cfg: Config, method: str) -> Guardrail:
    """The env one method trains in: the twist env under that method's :class:`Guardrail`."""
    return Guardrail(make_env(cfg, control="twist"), method, total_steps=cfg.train.total_steps)


class _Progress(BaseCallback):
    """Advances one progress bar that spans every ``learn`` chunk of a run."""

    def __init__(self, bar: Any) -> None:
        super().__init__()
        self.bar = bar

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(1)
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
        device="cpu",
        verbose=0,
    )


def _save_checkpoint(model: SAC, wrapper: Guardrail, run_dir: Path) -> None:
    staging = run_dir / "checkpoint.tmp"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    model.save(staging / "model.zip")
    model.save_replay_buffer(staging / "replay_buffer.pkl")
    state = {
        "num_timesteps": model.num_timesteps,
        "last_obs": model._last_obs,
        "last_original_obs": model._last_original_obs,
        "last_episode_starts": model._last_episode_starts,
        "wrapper": wrapper.get_state(),
        "action_space_rng": model.action_space.np_random.bit_generator.state,
        "python_rng": random.getstate(),
        "numpy_rng": np.random.get_state(),
        "torch_rng": torch.get_rng_state(),
    }
    with open(staging / "state.pkl", "wb") as f:
        pickle.dump(state, f)
    replace_dir(staging, run_dir / "checkpoint")


def _load_checkpoint(folder: Path, venv: DummyVecEnv, wrapper: Guardrail) -> SAC:
    model = SAC.load(folder / "model.zip", env=venv, device="cpu")
    model.load_replay_buffer(folder / "replay_buffer.pkl")
    with open(folder / "state.pkl", "rb") as f:
        state = pickle.load(f)
    # SB3's load re-seeds everything from the run's seed and asks the VecEnv to reset with
    # it at the next episode end; both would fork the run from the uninterrupted one.
    venv._reset_seeds()
    venv._reset_options()
    model._last_obs = state["last_obs"]
    model._last_original_obs = state["last_original_obs"]
    model._last_episode_starts = state["last_episode_starts"]
    wrapper.set_state(state["wrapper"])
    model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    random.setstate(state["python_rng"])
    np.random.set_state(state["numpy_rng"])
    torch.set_rng_state(state["torch_rng"])
    assert model.num_timesteps == state["num_timesteps"]
    return model


def train(
    cfg: Config,
    method: str,
    seed: int,
    out: str | Path,
    progress: bool | None = None,
    command: list[str] | None = None,
) -> Path:
    """Train one (method, seed) into ``out``; resume if it holds a checkpoint of this run.

    ``progress``: a progress bar (None: only on a terminal). Returns the run folder.
    Refuses (:class:`~guardrl.checkpoints.RunConfigMismatch`) a folder made with another config.
    """
    run_dir = open_run(Path(out), cfg.run_config(method, seed), command)
    total = cfg.train.total_steps
    snapshots = cfg.snapshot_steps()
    if all(snapshot_path(run_dir, s).exists() for s in snapshots):
        logger.info("%s: complete (%d snapshots), nothing to do", run_dir, len(snapshots))
        _write_done(run_dir, snapshots)
        return run_dir

    torch.set_num_threads(cfg.sac.torch_threads)
    wrapper = make_training_env(cfg, method)
    venv = DummyVecEnv([lambda: wrapper])
    checkpoint = latest_checkpoint(run_dir)
    if checkpoint is not None:
        model = _load_checkpoint(checkpoint, venv, wrapper)
        logger.info("%s: resuming from step %d", run_dir, model.num_timesteps)
    else:
        model = _new_model(cfg, venv, seed)
        logger.info("%s: starting %s seed %d for %d steps", run_dir, method, seed, total)

    from tqdm.auto import tqdm

    disable = (not sys.stderr.isatty()) if progress is None else (not progress)
    with tqdm(total=total, initial=model.num_timesteps, desc=f"{method} seed {seed}", unit="step",
              disable=disable, dynamic_ncols=True) as bar:
        callback = _Progress(bar)
        for step in snapshots:
            if step <= model.num_timesteps:
                continue
            model.learn(step - model.num_timesteps, reset_num_timesteps=False, callback=callback, progress_bar=False)
            path = snapshot_path(run_dir, step)
            path.parent.mkdir(exist_ok=True)
            tmp = path.with_name(path.stem + ".tmp.zip")
            model.policy.save(tmp)
            tmp.replace(path)
            if step % cfg.train.checkpoint_every == 0 and step < total:
                _save_checkpoint(model, wrapper, run_dir)
            logger.info("%s: step %d/%d", run_dir, step, total)
    for name in ("checkpoint", "checkpoint.old"):  # a finished run needs no resume state
        if (run_dir / name).exists():
            shutil.rmtree(run_dir / name)
    _write_done(run_dir, snapshots)
    return run_dir


def _write_done(run_dir: Path, snapshots: list[int]) -> None:
    """``done.json``: the marker of a finished run (the workflow's output of the train rule)."""
    import json

    done = {"snapshots": [snapshot_path(run_dir, s).name for s in snapshots], "steps": snapshots[-1]}
    tmp = run_dir / "done.json.tmp"
    tmp.write_text(json.dumps(done, indent=2))
    tmp.replace(run_dir / "done.json")
