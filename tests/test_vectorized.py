"""The vectorised backend is stable-baselines3's SAC: update for update, step for step, resume for resume."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import DummyVecEnv

from guardrl.backends.vectorized import VecSACLearner, stacked_from_sb3
from guardrl.config import from_dict
from guardrl.wrappers import make_training_env


def _sb3_model(cfg, seed: int) -> SAC:
    wrapper = make_training_env(cfg, "sac")
    s = cfg.sac
    model = SAC("MlpPolicy", DummyVecEnv([lambda: wrapper]), seed=seed, learning_rate=s.learning_rate,
                batch_size=s.batch_size, tau=s.tau, gamma=s.gamma, policy_kwargs={"net_arch": list(s.net_arch)})
    model.set_logger(configure(None, []))
    return model


@pytest.mark.parametrize("net_arch", [[64, 64], [256, 256]])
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
    B = cfg.sac.batch_size
    model = _sb3_model(cfg, seed=7)
    model.policy.double()
    model.log_ent_coef.data = model.log_ent_coef.data.double()
    others = [_sb3_model(cfg, seed=100 + k).policy.state_dict() for k in range(n - 1)]
    nets = stacked_from_sb3([model.policy.state_dict()] + others, [0.0] * n, 1.0, cfg.sac.learning_rate,
                            cfg.sac.gamma, cfg.sac.tau, dtype=torch.float64)
    rng = np.random.default_rng(0)
    pending: list[torch.Tensor] = []

    def rsample(self, sample_shape=torch.Size()):  # SB3's Normal.rsample, with our noise
        return self.loc + pending.pop(0) * self.scale

    monkeypatch.setattr(torch.distributions.Normal, "rsample", rsample)
    # SB3 casts observations to float32 before its networks; keep them float64 here
    monkeypatch.setattr("stable_baselines3.common.policies.preprocess_obs", lambda obs, *a, **k: obs)
    for update in range(100):
        f = lambda *shape: torch.as_tensor(rng.standard_normal((n, B, *shape)), dtype=torch.float64)  # noqa: E731
        obs, next_obs, noise, noise_next = f(4), f(4), f(1), f(1)
        actions = torch.as_tensor(rng.uniform(-1, 1, (n, B, 1)), dtype=torch.float64)
        rewards = f(1)
        dones = torch.as_tensor(rng.random((n, B, 1)) < 0.1, dtype=torch.float64)
        batch = ReplayBufferSamples(obs[0], actions[0], next_obs[0], dones[0], rewards[0])
        monkeypatch.setattr(model.replay_buffer, "sample", lambda *a, batch=batch, **k: batch)
        pending[:] = [noise[0], noise_next[0]]
        model.train(gradient_steps=1, batch_size=B)
        assert not pending
        losses = nets.update(obs, actions, rewards, next_obs, dones, noise, noise_next)
        logged = model.logger.name_to_value
        for key in ("critic_loss", "actor_loss", "ent_coef", "ent_coef_loss"):
            np.testing.assert_allclose(losses[key][0].item(), logged[f"train/{key}"], rtol=1e-9, atol=1e-12,
                                       err_msg=f"update {update}: {key}")
    ours, theirs = nets.sb3_state_dict(0), model.policy.state_dict()
    assert ours.keys() == theirs.keys()
    for key in theirs:
        torch.testing.assert_close(ours[key], theirs[key], rtol=1e-9, atol=1e-12, msg=lambda m: f"{key}: {m}")
    torch.testing.assert_close(nets.log_alpha[0].detach(), model.log_ent_coef.detach()[0], rtol=1e-9, atol=1e-12)
    # the optimisers' moments too (SB3: actor, critic, entropy coefficient)
    for ours_opt, theirs_opt in ((nets.actor_opt, model.actor.optimizer), (nets.critic_opt, model.critic.optimizer)):
        m_ours = sum(float(ours_opt.state[p]["exp_avg_sq"][0].sum()) for p in ours_opt.param_groups[0]["params"])
        m_theirs = sum(float(theirs_opt.state[p]["exp_avg_sq"].sum()) for p in theirs_opt.param_groups[0]["params"])
        assert m_ours == pytest.approx(m_theirs, rel=1e-9)
    if n > 1:  # the other seeds trained on their own data
        assert not torch.allclose(nets.actor[0][1], nets.actor[0][0])


def test_initial_weights_are_sb3s():
    cfg = from_dict({"sac": {"net_arch": [32, 32]}, "train": {"backend": "vectorized"}})
    learner = VecSACLearner.build(cfg, "sac", [4, 5])
    for k, seed in enumerate((4, 5)):
        theirs = _sb3_model(cfg, seed).policy.state_dict()
        ours = learner.nets.sb3_state_dict(k)
        assert all(torch.equal(ours[key], theirs[key]) for key in theirs)
