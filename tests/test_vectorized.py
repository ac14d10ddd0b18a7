"""The vectorised backend is stable-baselines3's SAC: update for update, step for step (its runs and
resume: tests/test_stacked_runs.py)."""

from __future__ import annotations

import copy

import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import sb3_model, sb3_moments, sb3_stepper, sb3_update_batches
from guardrl.backends.vectorized import VecSACLearner, stacked_from_sb3
from guardrl.config_loader import from_dict
from guardrl.env import VecUnicycle
from guardrl.config import PAPER_METHODS
from guardrl.methods import guard, spec
from guardrl.wrappers import make_training_env


def _moments_as_sb3(nets, moment: str) -> dict[str, torch.Tensor]:
    """Seed 0's Adam ``moment`` of the actor and critic, laid out as SB3's parameters (the weights' own transform)."""
    view = copy.copy(nets)
    view.actor = [nets.actor_opt.state[p][moment] for p in nets.actor]
    view.critic = [nets.critic_opt.state[p][moment] for p in nets.critic]
    view.target = view.critic
    return {k: v for k, v in type(nets).sb3_state_dict(view, 0).items() if not k.startswith("critic_target")}


@pytest.mark.parametrize("net_arch", [[64, 64], pytest.param([256, 256], marks=pytest.mark.slow)])
@pytest.mark.parametrize("n", [1, 3])
def test_updates_equal_sb3(net_arch, n, monkeypatch):
    """Seed 0 of a stacked learner, fed SB3's initial weights, SB3's minibatches and its noise,
    follows SB3's own SAC.train for 100 updates; the other seeds see other data.

    Both run in float64: in float32 the two differ in summation order (``bmm`` against
    ``addmm``), and Adam's normalisation turns that rounding into steps of up to the learning
    rate in coordinates whose gradient is a cancellation, so the weights drift apart by ~1e-4
    within 100 updates although every loss agrees to 1e-5 (measured). In float64 the same
    code agrees to ~1e-12.
    """
    cfg = from_dict({"sac": {"net_arch": net_arch}})
    model = sb3_model(cfg, seed=7)
    step = sb3_stepper(model, monkeypatch)
    others = [sb3_model(cfg, seed=100 + k).policy.state_dict() for k in range(n - 1)]
    nets = stacked_from_sb3([model.policy.state_dict()] + others, [0.0] * n, 1.0, cfg.sac.learning_rate,
                            cfg.sac.gamma, cfg.sac.tau, dtype=torch.float64)
    for update, batch in enumerate(sb3_update_batches(n, cfg.sac.batch_size, 100)):
        logged = step(*(x[0] for x in batch))
        losses = nets.update(*(torch.as_tensor(x, dtype=torch.float64) for x in batch))
        for key, value in logged.items():
            np.testing.assert_allclose(losses[key][0].item(), value, rtol=1e-9, atol=1e-12,
                                       err_msg=f"update {update}: {key}")
    ours, theirs = nets.sb3_state_dict(0), model.policy.state_dict()
    assert ours.keys() == theirs.keys()
    for key in theirs:
        torch.testing.assert_close(ours[key], theirs[key], rtol=1e-9, atol=1e-12, msg=lambda m: f"{key}: {m}")
    torch.testing.assert_close(nets.log_alpha[0].detach(), model.log_ent_coef.detach()[0], rtol=1e-9, atol=1e-12)
    # every Adam moment of the three optimisers (SB3: actor, critic, entropy coefficient), element by element
    for moment in ("exp_avg", "exp_avg_sq"):
        ours_m = _moments_as_sb3(nets, moment)
        theirs_m = {**sb3_moments(model.actor, model.actor.optimizer, "actor", moment),
                    **sb3_moments(model.critic, model.critic.optimizer, "critic", moment)}
        assert ours_m.keys() == theirs_m.keys() and len(theirs_m) > 0
        for key in theirs_m:
            torch.testing.assert_close(ours_m[key], theirs_m[key], rtol=1e-9, atol=1e-12,
                                       msg=lambda m: f"{moment} of {key}: {m}")
        torch.testing.assert_close(nets.alpha_opt.state[nets.log_alpha][moment][0],
                                   model.ent_coef_optimizer.state[model.log_ent_coef][moment][0], rtol=1e-9, atol=1e-12)
    if n > 1:  # the other seeds trained on their own data
        assert not torch.allclose(nets.actor[0][1], nets.actor[0][0])


def test_initial_weights_are_sb3s():
    cfg = from_dict({"sac": {"net_arch": [32, 32]}, "train": {"backend": "vectorized"}})
    learner = VecSACLearner.build(cfg, "sac", [4, 5])
    for k, seed in enumerate((4, 5)):
        theirs = sb3_model(cfg, seed).policy.state_dict()
        ours = learner.nets.sb3_state_dict(k)
        assert all(torch.equal(ours[key], theirs[key]) for key in theirs)


# -- the batched env and the methods' one implementation -----------------------------------


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_batched_env_and_guard_follow_the_gym_wrapper(method):
    """VecUnicycle + guard on 4 seeds == 4 gym envs under Guardrail, step for step, resets included."""
    cfg = from_dict({"env": {"max_steps": 60}, "train": {"total_steps": 400, "eval_every": 400,
                                                            "checkpoint_every": 400}, "values": {"fractions": [1.0]}})
    seeds = [3, 4, 5, 6]
    venv = VecUnicycle(cfg.env, cfg.cbf, seeds)
    wrappers = [make_training_env(cfg, method) for _ in seeds]
    obs = np.array([w.reset(seed=s)[0] for w, s in zip(wrappers, seeds)])
    np.testing.assert_array_equal(venv.obs(), obs)
    rng = np.random.default_rng(1)
    zone_steps = 0
    for t in range(400):
        omega = rng.uniform(-0.8, 0.8, len(seeds))
        omega[::2] = np.clip(3.0 * np.arctan2(venv.obs()[::2, 3], venv.obs()[::2, 2]), -0.7, 0.7)  # steer at it
        omega = omega.astype(np.float32)
        g = guard(spec(method), venv.pose, venv.obstacle, omega.astype(np.float64), wrappers[0].beta, cfg.cbf, cfg.env)
        out = venv.step(g.v.astype(np.float32), g.omega.astype(np.float32))
        for k, w in enumerate(wrappers):
            o, r, term, trunc, info = w.step(omega[k : k + 1])
            np.testing.assert_array_equal(venv.pose[k], w.unwrapped.pose)
            assert r == out.reward[k] + g.shaping[k]
            assert (term, trunc, info["zone"]) == (out.terminated[k], out.truncated[k], g.zone[k])
            np.testing.assert_array_equal(venv.obs()[k], o)
            if term or trunc:
                w.reset()
        zone_steps += int(g.zone.sum())
        venv.reset(out.terminated | out.truncated)
        np.testing.assert_array_equal(venv.pose, np.array([w.unwrapped.pose for w in wrappers]))
    assert zone_steps > 20  # the CBF zone was visited


# -- runs: tests/test_stacked_runs.py (both stacked backends) ---------------------------------


def test_several_seeds_need_a_seed_pattern(tmp_path):
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "train", "--method", "sac", "--seed", "0", "1",
                          "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert res.returncode == 2 and "{seed}" in res.stderr
