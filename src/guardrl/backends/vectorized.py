"""Stable-baselines3's SAC for N seeds of one method in one process, the seeds stacked on one axis.

It is SB3's algorithm (``stable_baselines3.SAC.train`` and its rollout loop), not a variant:
twin critics and their Polyak-averaged targets, automatic entropy tuning with SB3's target
entropy ``-dim(A)`` and ``log alpha`` parametrisation, Adam with SB3's settings for actor,
critics and ``log alpha``, ``learning_starts`` uniform actions, ``train_freq`` and
``gradient_steps``, the tanh-squashed Gaussian with SB3's log-prob correction, truncation
bootstrapped and termination not. What differs is only how the arithmetic is laid out: every
weight has a leading seed axis, a layer is one ``baddbmm`` for all seeds (the twin critics
of all seeds are one batch of 2N), each loss is the sum of the seeds' losses (so each seed
gets its own gradient) and the optimisers are ``foreach`` Adam over the stacked tensors
(Adam is elementwise, so stacking changes nothing). ``tests/test_vectorized.py`` checks it
against SB3 update for update.

Each seed has its own random streams (numpy PCG64 generators keyed by the seed): its env's
resets (seeded as gymnasium seeds ``reset(seed=seed)``), its exploration (warm-up actions and
the policy's sampling noise) and its minibatches (indices and reparameterisation noise),
drawn in blocks so that no Python loop over seeds runs per step. A seed's numbers therefore
do not depend on which other seeds share its batch. Initial weights are SB3's: seed ``s``
starts from the ``SACPolicy`` that ``SAC(seed=s)`` builds.

The environment is :class:`guardrl.env.VecUnicycle` (the env's own step and reset functions on
a batch) under :func:`guardrl.methods.guard` (the methods' one implementation), with the
closed-form CBF QP.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, SACPolicy

from guardrl.backends.common import (LOG_SQRT_2PI, TANH_EPS, EpisodeStats, policy_spaces, sb3_initial_states,
                                     sb3_policy)
from guardrl.run_folder import save_policy
from guardrl.config import Config
from guardrl.env import VecUnicycle
from guardrl.methods import beta, guard, spec

__all__ = ["StackedSAC", "VecSACLearner", "stacked_from_sb3"]

#: Draws per refill of a seed's random blocks.
_BLOCK = 256
#: Stream ids of a seed's generators (``SeedSequence(seed, spawn_key=(id,))``).
_ACT_STREAM, _BATCH_STREAM = 1, 2


# -- the stacked networks and the update ----------------------------------------------------


def _mlp(x: torch.Tensor, layers: list[tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
    """ReLU MLP over a batch of nets: ``x`` ``(G, B, in)``, each weight ``(G, in, out)``."""
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b, x, w)
        if i < len(layers) - 1:
            x = torch.relu_(x)
    return x


class StackedSAC:
    """The weights, optimisers and update of N independent SB3 SAC learners.

    Actor: hidden layers, then one head whose outputs are SB3's ``mu`` and ``log_std``.
    Critic and target: ``(N, 2, ...)`` weights (seed, then which of the twin Q-networks).
    """

    def __init__(self, actor: list[torch.Tensor], critic: list[torch.Tensor], target: list[torch.Tensor],
                 log_alpha: torch.Tensor | None, ent_coef: float, learning_rate: float, gamma: float, tau: float,
                 action_dim: int) -> None:
        self.actor, self.critic, self.target, self.log_alpha = actor, critic, target, log_alpha
        self.n = actor[0].shape[0]
        self.action_dim = action_dim
        self.gamma, self.tau = gamma, tau
        self.target_entropy = float(-action_dim)
        like = actor[0]
        self.fixed_alpha = torch.full((self.n,), float(ent_coef), dtype=like.dtype, device=like.device) \
            if log_alpha is None else None
        adam = dict(lr=learning_rate, fused=True)
        self.actor_opt = torch.optim.Adam(self.actor, **adam)
        self.critic_opt = torch.optim.Adam(self.critic, **adam)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], **adam) if log_alpha is not None else None

    # -- forward passes --
    def _layers(self, flat: list[torch.Tensor], detach: bool = False) -> list[tuple[torch.Tensor, torch.Tensor]]:
        ws = [t.detach() if detach else t for t in flat]
        return [(ws[i], ws[i + 1]) for i in range(0, len(ws), 2)]

    def actor_params(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mean, log_std)`` of the pre-squash Gaussian, each ``(N, B, A)``; ``obs`` ``(N, B, obs)``."""
        out = _mlp(obs, self._layers(self.actor))
        mean, log_std = out[..., : self.action_dim], out[..., self.action_dim :]
        return mean, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """SB3's ``action_log_prob`` with the given standard-normal ``noise``: ``(action, log_prob)``."""
        mean, log_std = self.actor_params(obs)
        std = torch.ones_like(mean) * log_std.exp()
        gaussian = mean + noise * std
        action = torch.tanh(gaussian)
        log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - LOG_SQRT_2PI).sum(-1)
        log_prob = log_prob - torch.log(1 - action**2 + TANH_EPS).sum(-1)
        return action, log_prob

    def q_values(self, obs: torch.Tensor, action: torch.Tensor, which: list[torch.Tensor],
                 detach: bool = False) -> torch.Tensor:
        """Both Q-networks of every seed: ``(N, 2, B, 1)``."""
        x = torch.cat([obs, action], dim=-1)
        n, b, d = x.shape
        x = x.unsqueeze(1).expand(n, 2, b, d).reshape(2 * n, b, d)
        layers = [(w.reshape(2 * n, *w.shape[2:]), bias.reshape(2 * n, *bias.shape[2:]))
                  for w, bias in self._layers(which, detach)]
        return _mlp(x, layers).view(n, 2, b, 1)

    # -- one gradient step of every seed (SB3's SAC.train, one iteration) --
    def update(self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, next_obs: torch.Tensor,
               dones: torch.Tensor, noise: torch.Tensor, noise_next: torch.Tensor) -> dict[str, torch.Tensor]:
        """One SAC update of every seed on its minibatch; per-seed losses ``(N,)``.

        ``obs`` ``(N, B, obs)``, ``actions`` ``(N, B, A)`` in [-1, 1], ``rewards`` and ``dones``
        ``(N, B, 1)``, ``noise`` and ``noise_next`` ``(N, B, A)``: the reparameterisation noise
        of the current and the next observations, in SB3's order of use.
        """
        actions_pi, log_prob = self.sample(obs, noise)
        log_prob = log_prob.unsqueeze(-1)
        losses: dict[str, torch.Tensor] = {}
        if self.log_alpha is not None:
            alpha = torch.exp(self.log_alpha.detach())
            alpha_loss = -(self.log_alpha[:, None, None] * (log_prob + self.target_entropy).detach()).mean(dim=(1, 2))
            self.alpha_opt.zero_grad()
            alpha_loss.sum().backward()
            self.alpha_opt.step()
            losses["ent_coef_loss"] = alpha_loss.detach()
        else:
            alpha = self.fixed_alpha
        losses["ent_coef"] = alpha
        a = alpha[:, None, None]
        with torch.no_grad():
            next_actions, next_log_prob = self.sample(next_obs, noise_next)
            next_q = self.q_values(next_obs, next_actions, self.target).min(dim=1).values
            next_q = next_q - a * next_log_prob.unsqueeze(-1)
            target_q = rewards + (1 - dones) * self.gamma * next_q
        current_q = self.q_values(obs, actions, self.critic)
        critic_loss = 0.5 * ((current_q - target_q.unsqueeze(1)) ** 2).mean(dim=(2, 3)).sum(dim=1)
        self.critic_opt.zero_grad()
        critic_loss.sum().backward()
        self.critic_opt.step()
        losses["critic_loss"] = critic_loss.detach()
        min_q_pi = self.q_values(obs, actions_pi, self.critic, detach=True).min(dim=1).values
        actor_loss = (a * log_prob - min_q_pi).mean(dim=(1, 2))
        self.actor_opt.zero_grad()
        actor_loss.sum().backward()
        self.actor_opt.step()
        losses["actor_loss"] = actor_loss.detach()
        with torch.no_grad():
            torch._foreach_mul_(self.target, 1 - self.tau)
            torch._foreach_add_(self.target, self.critic, alpha=self.tau)
        return losses

    # -- per-seed state: SB3 policy weights and optimiser moments --
    def sb3_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Seed ``k``'s weights as an SB3 ``SACPolicy`` state dict."""
        out: dict[str, torch.Tensor] = {}
        hidden = len(self.actor) // 2 - 1
        for i in range(hidden):
            out[f"actor.latent_pi.{2 * i}.weight"] = self.actor[2 * i][k].T
            out[f"actor.latent_pi.{2 * i}.bias"] = self.actor[2 * i + 1][k, 0]
        head_w, head_b = self.actor[-2][k], self.actor[-1][k, 0]
        a = self.action_dim
        out["actor.mu.weight"], out["actor.mu.bias"] = head_w[:, :a].T, head_b[:a]
        out["actor.log_std.weight"], out["actor.log_std.bias"] = head_w[:, a:].T, head_b[a:]
        for prefix, flat in (("critic", self.critic), ("critic_target", self.target)):
            for q in range(2):
                for i in range(len(flat) // 2):
                    out[f"{prefix}.qf{q}.{2 * i}.weight"] = flat[2 * i][k, q].T
                    out[f"{prefix}.qf{q}.{2 * i}.bias"] = flat[2 * i + 1][k, q, 0]
        return {key: t.detach().clone().contiguous() for key, t in out.items()}

    def optimizer_state(self, k: int) -> dict[str, Any]:
        """Seed ``k``'s Adam moments (and the shared step counts)."""
        out: dict[str, Any] = {}
        for name, opt in self._optimizers():
            for i, p in enumerate(opt.param_groups[0]["params"]):
                st = opt.state.get(p)
                if st:
                    out[f"{name}.{i}.step"] = st["step"].clone()
                    out[f"{name}.{i}.exp_avg"] = st["exp_avg"][k].clone()
                    out[f"{name}.{i}.exp_avg_sq"] = st["exp_avg_sq"][k].clone()
        return out

    def load_optimizer_states(self, states: list[dict[str, Any]]) -> None:
        """Stack per-seed :meth:`optimizer_state` dicts (one per seed, same steps) into the optimisers."""
        for name, opt in self._optimizers():
            for i, p in enumerate(opt.param_groups[0]["params"]):
                key = f"{name}.{i}"
                if f"{key}.step" not in states[0]:
                    continue
                steps = {float(s[f"{key}.step"]) for s in states}
                if len(steps) != 1:
                    raise ValueError(f"seeds at different optimiser steps {sorted(steps)} cannot share a batch")
                opt.state[p] = {
                    "step": states[0][f"{key}.step"].clone(),
                    "exp_avg": torch.stack([s[f"{key}.exp_avg"] for s in states]).to(p.device),
                    "exp_avg_sq": torch.stack([s[f"{key}.exp_avg_sq"] for s in states]).to(p.device),
                }

    def _optimizers(self):
        yield "actor", self.actor_opt
        yield "critic", self.critic_opt
        if self.alpha_opt is not None:
            yield "alpha", self.alpha_opt


def stacked_from_sb3(states: list[dict[str, torch.Tensor]], log_alphas: list[float] | None, ent_coef: float,
                     learning_rate: float, gamma: float, tau: float, device: str = "cpu",
                     dtype: torch.dtype = torch.float32) -> StackedSAC:
    """A :class:`StackedSAC` whose seed ``k`` holds the SB3 ``SACPolicy`` state dict ``states[k]``.

    ``log_alphas``: each seed's ``log`` entropy coefficient (None: the fixed ``ent_coef``).
    ``dtype``: SB3's float32 for training; the equality test also runs float64.
    """
    first = states[0]
    hidden = sorted({int(key.split(".")[2]) for key in first if key.startswith("actor.latent_pi.")})
    a = first["actor.mu.weight"].shape[0]

    def stack(fn: Callable[[dict[str, torch.Tensor]], torch.Tensor]) -> torch.Tensor:
        return torch.stack([fn(s) for s in states]).to(device=device, dtype=dtype).contiguous()

    actor = []
    for i in hidden:
        actor.append(stack(lambda s, i=i: s[f"actor.latent_pi.{i}.weight"].T))
        actor.append(stack(lambda s, i=i: s[f"actor.latent_pi.{i}.bias"][None]))
    actor.append(stack(lambda s: torch.cat([s["actor.mu.weight"], s["actor.log_std.weight"]]).T))
    actor.append(stack(lambda s: torch.cat([s["actor.mu.bias"], s["actor.log_std.bias"]])[None]))
    q_layers = sorted({int(key.split(".")[2]) for key in first if key.startswith("critic.qf0.")})

    def critic(prefix: str) -> list[torch.Tensor]:
        out = []
        for i in q_layers:
            out.append(stack(lambda s, i=i: torch.stack([s[f"{prefix}.qf{q}.{i}.weight"].T for q in range(2)])))
            out.append(stack(lambda s, i=i: torch.stack([s[f"{prefix}.qf{q}.{i}.bias"][None] for q in range(2)])))
        return out

    params = actor + critic("critic")
    for t in params:
        t.requires_grad_(True)
    log_alpha = None
    if log_alphas is not None:
        log_alpha = torch.tensor(log_alphas, dtype=dtype, device=device).requires_grad_(True)
    return StackedSAC(actor, params[len(actor):], critic("critic_target"), log_alpha, ent_coef, learning_rate,
                      gamma, tau, a)


# -- random streams ---------------------------------------------------------------------------


class _Blocks:
    """Per-seed generators drawn ``_BLOCK`` draws at a time; :meth:`next` gives draw t of every seed.

    A seed's state is the generator's state before the current block and the position in it,
    so a resumed run redraws the same block and goes on at the same place.
    """

    def __init__(self, seeds: list[int], stream: int, draw: Callable[[np.random.Generator], dict[str, np.ndarray]]):
        self.rngs = [np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(s), spawn_key=(stream,))))
                     for s in seeds]
        self.draw = draw
        self.pos = _BLOCK
        self.starts: list[dict | None] = [None] * len(seeds)
        self.block: dict[str, np.ndarray] = {}

    def _refill(self) -> None:
        self.starts = [r.bit_generator.state for r in self.rngs]
        parts = [self.draw(r) for r in self.rngs]
        self.block = {key: np.stack([p[key] for p in parts], axis=1) for key in parts[0]}  # (BLOCK, N, ...)
        self.pos = 0

    def next(self) -> dict[str, np.ndarray]:
        if self.pos == _BLOCK:
            self._refill()
        out = {key: v[self.pos] for key, v in self.block.items()}
        self.pos += 1
        return out

    def get_state(self, k: int) -> dict[str, Any]:
        """Seed ``k``'s place: the generator before the current block, and the position in it."""
        if self.pos == _BLOCK:  # the next draw refills from the generator as it is now
            return {"start": self.rngs[k].bit_generator.state, "pos": _BLOCK}
        return {"start": self.starts[k], "pos": self.pos}

    def set_states(self, states: list[dict[str, Any]]) -> None:
        """Restore every seed's :meth:`get_state` (all at the same position, as seeds in lockstep are)."""
        positions = {s["pos"] for s in states}
        if len(positions) != 1:
            raise ValueError(f"seeds at different stream positions {sorted(positions)} cannot share a batch")
        for r, s in zip(self.rngs, states):
            r.bit_generator.state = s["start"]
        pos = positions.pop()
        if pos < _BLOCK:
            self._refill()
        self.pos = pos


# -- the learner ------------------------------------------------------------------------------


class VecSACLearner:
    """N seeds of one method (see :class:`guardrl.backends.common.Learner` and the module doc)."""


    def __init__(self, cfg: Config, method: str, seeds: list[int]) -> None:
        self.cfg, self.seeds, self.method = cfg, list(seeds), spec(method)
        s = cfg.sac
        self.device = torch.device(cfg.train.device)
        torch.set_num_threads(s.torch_threads)
        self.venv = VecUnicycle(cfg.env, cfg.cbf, self.seeds)
        self.observation_space, self.action_space = policy_spaces(cfg)
        self.n = len(self.seeds)
        self.capacity = min(s.buffer_size, cfg.train.total_steps)
        d_obs = self.observation_space.shape[0]
        zeros = lambda *shape: torch.zeros((self.n, self.capacity, *shape), dtype=torch.float32, device=self.device)  # noqa: E731
        self.buf = {"obs": zeros(d_obs), "actions": zeros(1), "rewards": zeros(1), "next_obs": zeros(d_obs),
                    "dones": zeros(1)}
        self.t = 0
        self.n_updates = 0
        self.stats = EpisodeStats(self.n)
        self.act_blocks = _Blocks(self.seeds, _ACT_STREAM, lambda r: {
            "uniform": r.uniform(-1.0, 1.0, size=(_BLOCK, 1)).astype(np.float32),
            "noise": r.standard_normal((_BLOCK, 1), dtype=np.float32)})
        b = s.batch_size
        self.batch_blocks = _Blocks(self.seeds, _BATCH_STREAM, lambda r: {
            "u": r.random((_BLOCK, b)), "noise": r.standard_normal((_BLOCK, 2, b, 1), dtype=np.float32)})
        self._template: SACPolicy | None = None
        self.nets: StackedSAC

    def _stack(self, states: list[dict[str, torch.Tensor]], log_alphas: list[float] | None) -> StackedSAC:
        s = self.cfg.sac
        fixed = 1.0 if s.ent_coef == "auto" else float(s.ent_coef)
        return stacked_from_sb3(states, log_alphas, fixed, s.learning_rate, s.gamma, s.tau, str(self.device))

    @classmethod
    def build(cls, cfg: Config, method: str, seeds: list[int]) -> "VecSACLearner":
        self = cls(cfg, method, seeds)
        auto = cfg.sac.ent_coef == "auto"
        self.nets = self._stack(sb3_initial_states(cfg, self.seeds), [0.0] * self.n if auto else None)  # SB3: log(1.0)
        return self

    @classmethod
    def load(cls, cfg: Config, method: str, seeds: list[int], folders: list[Path]) -> "VecSACLearner":
        self = cls(cfg, method, seeds)
        parts = [torch.load(Path(f) / "learner.pt", weights_only=True) for f in folders]
        meta = [json.loads((Path(f) / "state.json").read_text()) for f in folders]
        for key in ("t", "n_updates"):
            if len({m[key] for m in meta}) != 1:
                raise ValueError(f"checkpoints at different {key} cannot share a batch: {[m[key] for m in meta]}")
        self.t, self.n_updates = meta[0]["t"], meta[0]["n_updates"]
        auto = cfg.sac.ent_coef == "auto"
        self.nets = self._stack([p["policy"] for p in parts], [float(p["log_alpha"]) for p in parts] if auto else None)
        self.nets.load_optimizer_states([p["optim"] for p in parts])
        for k, (f, m) in enumerate(zip(folders, meta)):
            with np.load(Path(f) / "buffer.npz") as data:
                for key in self.buf:
                    n = data[key].shape[0]
                    self.buf[key][k, :n] = torch.from_numpy(data[key]).to(self.device)
            self.venv.set_state(k, m["env"])
            self.stats.set_state(k, m["episode_stats"])
        self.act_blocks.set_states([m["act_stream"] for m in meta])
        self.batch_blocks.set_states([m["batch_stream"] for m in meta])
        return self

    @property
    def num_timesteps(self) -> int:
        return self.t

    def learn(self, until: int, bar: Any = None) -> list[list[dict[str, Any]]]:
        cfg, s = self.cfg, self.cfg.sac
        total = cfg.train.total_steps
        rows: list[list[dict[str, Any]]] = [[] for _ in range(self.n)]
        low, high = self.action_space.low, self.action_space.high
        obs = self.venv.obs()
        while self.t < until:
            draw = self.act_blocks.next()
            if self.t < s.learning_starts:
                scaled = draw["uniform"]
            else:
                with torch.no_grad():
                    obs_t = torch.from_numpy(obs).to(self.device)[:, None, :]
                    noise = torch.from_numpy(draw["noise"]).to(self.device)[:, None, :]
                    scaled = self.nets.sample(obs_t, noise)[0][:, 0, :].cpu().numpy()
            omega_rl = (low + 0.5 * (scaled + 1.0) * (high - low))[:, 0]  # SB3's unscale_action
            b = beta(self.t, total)
            g = guard(self.method, self.venv.pose, self.venv.obstacle, omega_rl.astype(np.float64), b, cfg.cbf, cfg.env)
            out = self.venv.step(g.v.astype(np.float32), g.omega.astype(np.float32))  # as Guardrail's float32 twist
            learner_reward = out.reward + g.shaping
            next_obs = self.venv.obs()
            pos = self.t % self.capacity
            for key, value in (("obs", obs), ("actions", scaled), ("rewards", learner_reward[:, None]),
                               ("next_obs", next_obs), ("dones", out.terminated[:, None])):
                self.buf[key][:, pos] = torch.as_tensor(np.asarray(value, dtype=np.float32), device=self.device)
            done = out.terminated | out.truncated
            self.t += 1
            for k, r in enumerate(self.stats.update(self.t, out.reward, learner_reward, out.events["in_collision"],
                                                    g.zone, out.events["goal_reached"], done, b)):
                rows[k] += r
            self.venv.reset(done)
            obs = self.venv.obs() if done.any() else next_obs
            if self.t > s.learning_starts and self.t % s.train_freq == 0:
                for _ in range(s.gradient_steps):
                    self._update()
            if bar is not None:
                bar.update(self.n)
        return rows

    def _minibatch(self) -> tuple[torch.Tensor, ...]:
        draw = self.batch_blocks.next()
        upper = min(self.t, self.capacity)
        idx = np.minimum((draw["u"] * upper).astype(np.int64), upper - 1)  # (N, B), uniform on [0, upper)
        idx_t = torch.from_numpy(idx).to(self.device)
        rows = torch.arange(self.n, device=self.device)[:, None]
        batch = tuple(self.buf[key][rows, idx_t] for key in ("obs", "actions", "rewards", "next_obs", "dones"))
        noise = torch.from_numpy(draw["noise"]).to(self.device)  # (N, 2, B, 1)
        return (*batch, noise[:, 0], noise[:, 1])

    def _update(self) -> dict[str, torch.Tensor]:
        self.n_updates += 1
        return self.nets.update(*self._minibatch())

    def _template_policy(self) -> SACPolicy:
        if self._template is None:
            self._template = sb3_policy(self.cfg)
        return self._template

    def save_snapshot(self, k: int, path: Path) -> None:
        policy = self._template_policy()
        policy.load_state_dict(self.nets.sb3_state_dict(k))
        save_policy(policy, path)

    def save_checkpoint(self, k: int, folder: Path) -> None:
        folder = Path(folder)
        nets = self.nets
        log_alpha = nets.log_alpha[k].detach().clone() if nets.log_alpha is not None else torch.tensor(float("nan"))
        torch.save({"policy": nets.sb3_state_dict(k), "log_alpha": log_alpha, "optim": nets.optimizer_state(k)},
                   folder / "learner.pt")
        n = min(self.t, self.capacity)
        np.savez(folder / "buffer.npz", **{key: v[k, :n].cpu().numpy() for key, v in self.buf.items()})
        meta = {"t": self.t, "n_updates": self.n_updates, "env": self.venv.get_state(k),
                "episode_stats": self.stats.get_state(k), "act_stream": self.act_blocks.get_state(k),
                "batch_stream": self.batch_blocks.get_state(k)}
        (folder / "state.json").write_text(json.dumps(meta))
