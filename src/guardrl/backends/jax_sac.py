"""Stable-baselines3's SAC for N seeds of one method as one compiled JAX program (``train.backend: jax``).

The same algorithm as :mod:`guardrl.backends.sb3` and :mod:`guardrl.backends.vectorized`
(SB3's ``SAC.train`` and its rollout loop, SB3's defaults), written as pure functions in the
manner of PureJaxRL: one seed's SAC update (:func:`sac_update`) is ``vmap``-ped over seeds, and
the whole loop, the policy's action, the method's blend and the closed-form CBF QP
(:func:`guardrl.methods.guard`), the environment's step, events and resets
(:mod:`guardrl.env`'s functions, traced with ``jax.numpy``), the replay ring buffer, minibatch
sampling and the update, runs as one ``lax.scan`` over a chunk of steps. Python runs only
between chunks: to write snapshots, checkpoints and training-log rows.

SB3's rollout rules, as the other backends follow them: ``learning_starts`` uniform warm-up
actions, then the policy's sampled action; one transition per step into the ring buffer (the
policy's own scaled action, the learner's reward, the true next observation, ``done`` on
termination only, truncation bootstrapped); after the step that brings the step count ``t``
past ``learning_starts``, and every ``train_freq`` steps, ``gradient_steps`` updates, each on a
minibatch drawn with replacement from the filled part of the buffer.

Random streams are per seed and stateless: the warm-up action and exploration noise of step
``t`` are drawn from ``fold_in(key(seed, act), t)``, update ``u``'s minibatch indices and
reparameterisation noise from ``fold_in(key(seed, batch), u)``, the scenario of a reset after
step ``t`` from ``fold_in(key(seed, env), t)``. A seed's numbers therefore depend on nothing but
its seed (not on the other seeds of its batch), and a checkpoint needs no generator state.
Initial weights are SB3's (``SAC(seed=s)``'s ``SACPolicy``); networks train in float32 as SB3's
do, the environment and the QP run in float64 as the NumPy env does (``jax_enable_x64``).

On CPU XLA's flags are :mod:`guardrl.kernels`'s (set when guardrl is imported, before JAX
starts): LLVM's code capped at AVX2, no library fusions, one thread per dot; and one thread per
job (``PJRT_NPROC=1`` unless set: XLA's pool otherwise has a thread per core, and two jobs on two
cores ran four busy threads);
``train.device: cuda`` runs the same program on a GPU.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

# One thread per job: XLA's CPU client sizes its pool from PJRT_NPROC (else one thread per core),
# read when the client starts. A job is given one core; its bits do not depend on the pool's size.
os.environ.setdefault("PJRT_NPROC", "1")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402
from jax import lax  # noqa: E402

from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN  # noqa: E402

from guardrl.backends.common import (  # noqa: E402
    LOG_SQRT_2PI,
    TANH_EPS,
    EpisodeStats,
    policy_spaces,
    sb3_initial_states,
    sb3_policy,
)
from guardrl.run_folder import save_policy  # noqa: E402
from guardrl.config import Config, EnvConfig  # noqa: E402
from guardrl.cbf import CBFParams  # noqa: E402
from guardrl.env import MAX_RESET_TRIES, clipped_obs, goal_fits, start_fits, transition  # noqa: E402
from guardrl.methods import MethodSpec, beta, guard, spec  # noqa: E402

jax.config.update("jax_enable_x64", True)

__all__ = ["JaxSACLearner", "SACConsts", "SACState", "draw_scenario", "exploration", "init_state", "make_chunk",
           "minibatch", "sac_update", "seed_keys", "to_sb3"]

#: Stream ids of a seed's keys: exploration, minibatches, env resets.
_ACT, _BATCH, _ENV = 1, 2, 3
#: Steps per compiled scan (a learn() call runs whole chunks of at most this many steps).
CHUNK = 1000
#: SB3's state-dict prefix of each of the three networks (the pytrees hold the rest of the key).
_PREFIX = {"actor": "actor.", "critic": "critic.", "target": "critic_target."}

Params = dict[str, jax.Array]


# -- one seed's networks and its SAC update --------------------------------------------------


class SACConsts(NamedTuple):
    """What an update needs besides the state (static under ``jit``)."""

    gamma: float
    """Discount."""
    tau: float
    """Polyak coefficient of the target critics."""
    target_entropy: float
    """SB3's ``-dim(A)``."""
    auto_alpha: bool
    """Whether log alpha is learned (SB3's ``ent_coef="auto"``)."""
    fixed_alpha: float
    """The entropy coefficient when it is not learned."""
    learning_rate: float
    """Adam's step size (all three optimisers)."""


class SACState(NamedTuple):
    """One seed's weights and optimiser states (a leading seed axis when batched)."""

    actor: Params
    critic: Params
    target: Params
    log_alpha: jax.Array
    actor_opt: Any
    critic_opt: Any
    alpha_opt: Any


def _adam(c: SACConsts) -> optax.GradientTransformation:
    return optax.adam(c.learning_rate, b1=0.9, b2=0.999, eps=1e-8)  # torch.optim.Adam's defaults, as SB3's


def _linear(p: Params, name: str, x: jax.Array) -> jax.Array:
    return x @ p[name + ".weight"].T + p[name + ".bias"]


def _n_layers(p: Params, stem: str) -> int:
    return len({k for k in p if k.startswith(stem) and k.endswith(".weight")})


def actor_dist(actor: Params, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(mean, log_std)`` of SB3's pre-squash Gaussian; ``obs`` ``(B, obs)``."""
    x = obs
    for i in range(_n_layers(actor, "latent_pi.")):
        x = jax.nn.relu(_linear(actor, f"latent_pi.{2 * i}", x))
    return _linear(actor, "mu", x), jnp.clip(_linear(actor, "log_std", x), LOG_STD_MIN, LOG_STD_MAX)


def sample(actor: Params, obs: jax.Array, noise: jax.Array) -> tuple[jax.Array, jax.Array]:
    """SB3's ``action_log_prob`` with the given standard-normal ``noise``: ``(action, log_prob)``."""
    mean, log_std = actor_dist(actor, obs)
    std = jnp.exp(log_std)
    gaussian = mean + noise * std
    action = jnp.tanh(gaussian)
    log_prob = jnp.sum(-((gaussian - mean) ** 2) / (2 * std**2) - jnp.log(std) - LOG_SQRT_2PI, axis=-1)
    return action, log_prob - jnp.sum(jnp.log(1 - action**2 + TANH_EPS), axis=-1)


def q_values(critic: Params, obs: jax.Array, action: jax.Array) -> jax.Array:
    """Both Q-networks: ``(2, B, 1)``."""
    x0 = jnp.concatenate([obs, action], axis=-1)
    n = _n_layers(critic, "qf0.")
    out = []
    for q in range(2):
        x = x0
        for i in range(n):
            x = _linear(critic, f"qf{q}.{2 * i}", x)
            if i < n - 1:
                x = jax.nn.relu(x)
        out.append(x)
    return jnp.stack(out)


def init_state(c: SACConsts, sb3_state: dict[str, Any], log_alpha: float, dtype=jnp.float32) -> SACState:
    """One seed's state from an SB3 ``SACPolicy`` state dict of torch tensors (and ``log alpha``), with
    fresh Adam moments."""
    nets = {name: {k[len(pre):]: jnp.asarray(v.detach().cpu().numpy(), dtype=dtype)
                   for k, v in sb3_state.items() if k.startswith(pre)} for name, pre in _PREFIX.items()}
    la = jnp.asarray(log_alpha, dtype=dtype)
    adam = _adam(c)
    return SACState(nets["actor"], nets["critic"], nets["target"], la, adam.init(nets["actor"]),
                    adam.init(nets["critic"]), adam.init(la))


def to_sb3(st: SACState) -> dict[str, np.ndarray]:
    """One seed's weights as an SB3 ``SACPolicy`` state dict (NumPy arrays)."""
    return {pre + k: np.asarray(v) for name, pre in _PREFIX.items() for k, v in getattr(st, name).items()}


def sac_update(c: SACConsts, st: SACState, obs: jax.Array, actions: jax.Array, rewards: jax.Array,
               next_obs: jax.Array, dones: jax.Array, noise: jax.Array,
               noise_next: jax.Array) -> tuple[SACState, dict[str, jax.Array]]:
    """One iteration of SB3's ``SAC.train`` for one seed: ``(new state, losses)``.

    ``obs`` ``(B, obs)``, ``actions`` ``(B, A)`` in [-1, 1], ``rewards`` and ``dones`` ``(B, 1)``,
    ``noise`` and ``noise_next`` ``(B, A)``: the reparameterisation noise of the current and
    next observations, in SB3's order of use. The order is SB3's: entropy coefficient (with
    alpha read before its step), then the critics against the targets, then the actor against
    the updated critics with the actions sampled before any step, then Polyak.
    """
    adam = _adam(c)
    _, log_prob = sample(st.actor, obs, noise)
    log_prob = log_prob[:, None]
    losses: dict[str, jax.Array] = {}
    log_alpha, alpha_opt = st.log_alpha, st.alpha_opt
    if c.auto_alpha:
        alpha = jnp.exp(st.log_alpha)
        target = lax.stop_gradient(log_prob + c.target_entropy)
        ent_loss, grad = jax.value_and_grad(lambda la: -jnp.mean(la * target))(st.log_alpha)
        updates, alpha_opt = adam.update(grad, st.alpha_opt, st.log_alpha)
        log_alpha = optax.apply_updates(st.log_alpha, updates)
        losses["ent_coef_loss"] = ent_loss
    else:
        alpha = jnp.asarray(c.fixed_alpha, dtype=log_prob.dtype)
    losses["ent_coef"] = alpha
    next_actions, next_log_prob = sample(st.actor, next_obs, noise_next)
    next_q = jnp.min(q_values(st.target, next_obs, next_actions), axis=0) - alpha * next_log_prob[:, None]
    target_q = lax.stop_gradient(rewards + (1 - dones) * c.gamma * next_q)

    def critic_loss(critic: Params) -> jax.Array:
        current = q_values(critic, obs, actions)
        return 0.5 * (jnp.mean((current[0] - target_q) ** 2) + jnp.mean((current[1] - target_q) ** 2))

    losses["critic_loss"], grads = jax.value_and_grad(critic_loss)(st.critic)
    updates, critic_opt = adam.update(grads, st.critic_opt, st.critic)
    critic = optax.apply_updates(st.critic, updates)

    def actor_loss(actor: Params) -> jax.Array:
        actions_pi, lp = sample(actor, obs, noise)
        return jnp.mean(alpha * lp[:, None] - jnp.min(q_values(critic, obs, actions_pi), axis=0))

    losses["actor_loss"], grads = jax.value_and_grad(actor_loss)(st.actor)
    updates, actor_opt = adam.update(grads, st.actor_opt, st.actor)
    actor = optax.apply_updates(st.actor, updates)
    target_nets = jax.tree.map(lambda t, w: t * (1 - c.tau) + w * c.tau, st.target, critic)
    return SACState(actor, critic, target_nets, log_alpha, actor_opt, critic_opt, alpha_opt), losses


# -- the whole loop: N seeds, one chunk of steps ----------------------------------------------


class EnvState(NamedTuple):
    """A seed's episode: the scenario, its step count and the running per-episode sums."""

    pose: jax.Array
    goal: jax.Array
    obstacle: jax.Array
    steps: jax.Array
    sums: jax.Array
    """``(5,)``: return, shaped return, length, collision steps, zone steps (EpisodeStats' fields)."""


class Buffer(NamedTuple):
    """The replay ring buffers, ``(N, capacity, ...)`` float32 (one seed's: ``(capacity, ...)``)."""

    obs: jax.Array
    actions: jax.Array
    rewards: jax.Array
    next_obs: jax.Array
    dones: jax.Array


class Seed(NamedTuple):
    """One seed's learner and episode (a leading seed axis in :class:`Carry`)."""

    sac: SACState
    env: EnvState
    keys: jax.Array
    """The seed's stream keys, indexed by ``_ACT``, ``_BATCH``, ``_ENV``."""


class Carry(NamedTuple):
    """The compiled loop's whole state: the shared step and update counts, every seed's learner
    and episode, and every seed's replay buffer."""

    t: jax.Array
    n_updates: jax.Array
    seeds: Seed
    buf: Buffer


def draw_scenario(env: EnvConfig, cbf: CBFParams, key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """One scenario by rejection, uniform on those :func:`guardrl.env.goal_fits` and
    :func:`guardrl.env.start_fits` accept: the law of :func:`guardrl.env.draw_scenario`, drawn from ``key``.

    A compiled loop cannot raise: after :data:`guardrl.env.MAX_RESET_TRIES` rejected proposals the last one is
    kept (where the NumPy reset raises). With the paper's geometry 63% of proposals pass.
    """
    half = env.arena_half_size

    def propose(k):
        u = jax.random.uniform(k, (7,), dtype=jnp.float64, minval=-1.0, maxval=1.0)
        obstacle, goal = half * u[0:2], half * u[2:4]
        pose = jnp.stack([half * u[4], half * u[5], jnp.pi * u[6]])
        return pose, goal, obstacle, goal_fits(env, goal, obstacle) & start_fits(env, cbf, pose, goal, obstacle)

    def cond(c):
        ok, tries = c[3], c[4]
        return (~ok) & (tries < MAX_RESET_TRIES)

    def body(c):
        tries = c[4]
        return (*propose(jax.random.fold_in(key, tries)), tries + 1)

    pose, goal, obstacle, _, _ = lax.while_loop(cond, body, (*propose(jax.random.fold_in(key, 0)), jnp.asarray(1)))
    return pose, goal, obstacle


def exploration(key: jax.Array) -> tuple[jax.Array, jax.Array]:
    """One step's ``(uniform warm-up action in [-1, 1], policy noise)``, each ``(1,)`` float32."""
    k_u, k_n = jax.random.split(key)
    return (jax.random.uniform(k_u, (1,), dtype=jnp.float32, minval=-1.0, maxval=1.0),
            jax.random.normal(k_n, (1,), dtype=jnp.float32))


def minibatch(buf: Buffer, key: jax.Array, upper: jax.Array, size: int) -> tuple[jax.Array, ...]:
    """One seed's minibatch: ``size`` rows drawn uniformly, with replacement, from the first ``upper``
    (the filled part of the ring), then the reparameterisation noise of the current and next observations."""
    k_i, k_n = jax.random.split(key)
    idx = jax.random.randint(k_i, (size,), 0, upper)
    noise = jax.random.normal(k_n, (2, size, 1), dtype=jnp.float32)
    return tuple(x[idx] for x in buf) + (noise[0], noise[1])


def seed_keys(seed: int) -> jax.Array:
    """A seed's stream keys ``(4,)``, indexed by the stream ids ``_ACT``, ``_BATCH``, ``_ENV``."""
    return jnp.stack([jax.random.fold_in(jax.random.key(int(seed)), i) for i in range(4)])


def make_chunk(cfg: Config, method: MethodSpec, length: int, seed_axis: str = "map"):
    """A jitted ``Carry -> (Carry, records)`` running ``length`` steps of every seed.

    One seed's act-and-step (``act_step`` inside) and one seed's update are written once and
    mapped over the seeds: ``seed_axis="map"`` (CPU) runs them as a loop over seeds, so every
    seed runs the very same compiled code whatever its batch and its numbers do not depend on
    the batch bit for bit; ``"vmap"`` (GPU) runs the seeds as one wide program, equal to the
    loop up to rounding. The replay buffers stay outside the map (a loop over seeds would copy
    them each step): the step writes every seed's transition at once, and each update gathers
    every seed's minibatch at once before the mapped update.
    ``records``: per step, ``done`` ``(L, N)``, the per-episode sums after the step ``(L, N, 5)``,
    ``goal`` ``(L, N)`` and ``beta`` ``(L,)``: what the training log's rows are made of.
    """
    s = cfg.sac
    env, p = cfg.env, cfg.cbf
    consts = _consts(cfg)
    total = cfg.train.total_steps
    _, act_space = policy_spaces(cfg)
    low, high = jnp.asarray(act_space.low), jnp.asarray(act_space.high)
    f32 = lambda x: jnp.asarray(x, dtype=jnp.float32)  # noqa: E731
    over_seeds = {"map": lax.map, "vmap": lambda f, xs: jax.vmap(f)(xs)}[seed_axis]

    def learns(t):
        return (t > s.learning_starts) & (t % s.train_freq == 0)

    def act_step(t: jax.Array, sd: Seed) -> tuple[EnvState, tuple, tuple]:
        """One seed's env step from ``t`` steps done: its new episode state, its transition, its record."""
        e = sd.env
        obs = clipped_obs(env, e.pose, e.goal, e.obstacle)  # (4,) float32
        uniform, noise = exploration(jax.random.fold_in(sd.keys[_ACT], t))
        policy = sample(sd.sac.actor, obs[None], noise[None])[0][0]
        scaled = jnp.where(t < s.learning_starts, uniform, policy)
        omega_rl = (low + 0.5 * (scaled + 1.0) * (high - low))[0]  # SB3's unscale_action, float32
        g = guard(method, e.pose, e.obstacle, omega_rl.astype(jnp.float64), beta(t, total), p, env)
        out = transition(env, p, e.pose, e.goal, e.obstacle, e.steps, g.v.astype(jnp.float32),
                         g.omega.astype(jnp.float32))  # as Guardrail's float32 twist
        learner_reward = out.reward + g.shaping
        stored = (obs, f32(scaled), f32(learner_reward)[None], clipped_obs(env, out.pose, e.goal, e.obstacle),
                  f32(out.terminated)[None])
        done = out.terminated | out.truncated
        sums = e.sums + jnp.stack([out.reward, learner_reward, 1.0, out.events["in_collision"], g.zone])
        reset_key = jax.random.fold_in(sd.keys[_ENV], t + 1)
        pose, goal, obstacle = lax.cond(done, lambda: draw_scenario(env, p, reset_key),
                                        lambda: (out.pose, e.goal, e.obstacle))
        env_state = EnvState(pose, goal, obstacle, jnp.where(done, 0, out.steps), jnp.where(done, 0.0, sums))
        return env_state, stored, (done, sums, out.events["goal_reached"])

    def updates(c: Carry) -> SACState:
        """The ``gradient_steps`` updates of every seed after step ``c.t``: each gathers all the seeds'
        minibatches, then runs the mapped update. Only the learners are carried through the loop (and
        the ``lax.cond`` around it); the replay buffer is read, never passed through (measured no
        faster than carrying it, within noise; the same bits)."""
        upper = jnp.minimum(c.t, c.buf.obs.shape[1])

        def update(i: jax.Array, sac: SACState) -> SACState:
            keys = jax.vmap(jax.random.fold_in, in_axes=(0, None))(c.seeds.keys[:, _BATCH], c.n_updates + i)
            data = jax.vmap(minibatch, in_axes=(0, 0, None, None))(c.buf, keys, upper, s.batch_size)
            return over_seeds(lambda x: sac_update(consts, x[0], *x[1])[0], (sac, data))

        return lax.fori_loop(0, s.gradient_steps, update, c.seeds.sac)

    def step(c: Carry, _) -> tuple[Carry, tuple]:
        env_state, stored, (done, sums, goal) = over_seeds(lambda sd: act_step(c.t, sd), c.seeds)
        pos = c.t % c.buf.obs.shape[1]
        buf = Buffer(*(b.at[:, pos].set(x) for b, x in zip(c.buf, stored)))
        t = c.t + 1
        c = Carry(t, c.n_updates, c.seeds._replace(env=env_state), buf)
        sac = lax.cond(learns(t), lambda: updates(c), lambda: c.seeds.sac)
        c = c._replace(seeds=c.seeds._replace(sac=sac))
        n_updates = c.n_updates + jnp.where(learns(t), s.gradient_steps, 0)
        return c._replace(n_updates=n_updates), (done, sums, goal, beta(t - 1, total))

    def run(c: Carry):
        return lax.scan(step, c, None, length=length)

    return jax.jit(run, donate_argnums=0)


def _consts(cfg: Config) -> SACConsts:
    s = cfg.sac
    auto = s.ent_coef == "auto"
    target_entropy = -float(np.prod(policy_spaces(cfg)[1].shape))  # SB3's -dim(A)
    return SACConsts(float(s.gamma), float(s.tau), target_entropy, auto, 1.0 if auto else float(s.ent_coef),
                     float(s.learning_rate))


# -- the learner ------------------------------------------------------------------------------


def _device(name: str):
    if name == "cpu":
        return jax.devices("cpu")[0]
    if name.startswith("cuda"):
        index = int(name.split(":")[1]) if ":" in name else 0
        return jax.devices("gpu")[index]
    raise ValueError(f"train.device {name!r} is not supported by the jax backend; use 'cpu' or 'cuda[:N]'")


def _flat(tree: Any) -> dict[str, np.ndarray]:
    """A pytree's leaves by their path (``jax.tree_util.keystr``): what an ``.npz`` holds."""
    return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in jax.tree_util.tree_leaves_with_path(tree)}


def _unflat(template: Any, arrays: dict[str, np.ndarray]) -> Any:
    """``template`` with every leaf replaced by the array of its path (checked: names, shapes, dtypes)."""
    paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    leaves = []
    for path, leaf in paths:
        key = jax.tree_util.keystr(path)
        if key not in arrays:
            raise ValueError(f"checkpoint lacks {key!r}")
        value = arrays[key]
        if value.shape != np.shape(leaf) or value.dtype != np.asarray(leaf).dtype:
            raise ValueError(f"checkpoint's {key!r} is {value.dtype}{value.shape}, expected "
                             f"{np.asarray(leaf).dtype}{np.shape(leaf)}")
        leaves.append(jnp.asarray(value))
    return jax.tree_util.tree_unflatten(treedef, leaves)


#: Compiled chunks by (config, method, length, seed axis): a learner of the same run shape reuses them.
_CHUNKS: dict[tuple, Any] = {}


class JaxSACLearner:
    """N seeds of one method as one compiled program (see :class:`guardrl.backends.common.Learner`)."""


    def __init__(self, cfg: Config, method: str, seeds: list[int], carry: Carry) -> None:
        self.cfg, self.seeds, self.method = cfg, list(seeds), spec(method)
        self.n = len(self.seeds)
        self.device = _device(cfg.train.device)
        # CPU: the config's (a loop over seeds by default); GPU: always one vmap-ped program.
        self.seed_axis = cfg.train.seed_axis if self.device.platform == "cpu" else "vmap"
        self.carry = jax.device_put(carry, self.device)
        self._template = None

    @staticmethod
    def _stack(cfg: Config, t: int, n_updates: int, seeds: list[Seed],
               filled: list[dict[str, np.ndarray]] | None = None) -> Carry:
        """The loop's state of these seeds; ``filled``: each seed's first buffer rows (from a checkpoint)."""
        cap = min(cfg.sac.buffer_size, cfg.train.total_steps)
        obs_dim = policy_spaces(cfg)[0].shape[0]
        dims = {"obs": obs_dim, "actions": 1, "rewards": 1, "next_obs": obs_dim, "dones": 1}
        buf = {k: np.zeros((len(seeds), cap, d), dtype=np.float32) for k, d in dims.items()}
        for i, rows in enumerate(filled or []):
            for k, v in rows.items():
                buf[k][i, : len(v)] = v
        return Carry(jnp.asarray(t), jnp.asarray(n_updates), jax.tree.map(lambda *xs: jnp.stack(xs), *seeds),
                     Buffer(**{k: jnp.asarray(v) for k, v in buf.items()}))

    @classmethod
    def build(cls, cfg: Config, method: str, seeds: list[int]) -> "JaxSACLearner":
        c = _consts(cfg)
        parts = []
        for seed, sd in zip(seeds, sb3_initial_states(cfg, seeds)):
            pose, goal, obstacle = draw_scenario(cfg.env, cfg.cbf, jax.random.fold_in(seed_keys(seed)[_ENV], 0))
            start = EnvState(pose, goal, obstacle, jnp.asarray(0), jnp.zeros(5))
            parts.append(Seed(init_state(c, sd, 0.0), start, seed_keys(seed)))  # SB3: log alpha = log(1.0)
        return cls(cfg, method, seeds, cls._stack(cfg, 0, 0, parts))

    @classmethod
    def load(cls, cfg: Config, method: str, seeds: list[int], folders: list[Path]) -> "JaxSACLearner":
        template = init_state(_consts(cfg), sb3_initial_states(cfg, [0])[0], 0.0)
        metas = [json.loads((Path(f) / "state.json").read_text()) for f in folders]
        for key in ("t", "n_updates"):
            if len({m[key] for m in metas}) != 1:
                raise ValueError(f"checkpoints at different {key} cannot share a batch: {[m[key] for m in metas]}")
        parts, filled = [], []
        for seed, f in zip(seeds, folders):
            arrays = {}
            for name in ("learner", "env", "buffer"):
                with np.load(Path(f) / f"{name}.npz", allow_pickle=False) as data:
                    arrays[name] = dict(data)
            env = EnvState(**{k: jnp.asarray(arrays["env"][k]) for k in EnvState._fields})
            parts.append(Seed(_unflat(template, arrays["learner"]), env, seed_keys(seed)))
            filled.append(arrays["buffer"])
        return cls(cfg, method, seeds, cls._stack(cfg, metas[0]["t"], metas[0]["n_updates"], parts, filled))

    @property
    def num_timesteps(self) -> int:
        return int(self.carry.t)

    def _chunk(self, length: int):
        key = (json.dumps(self.cfg.to_dict(), sort_keys=True), self.method.name, length, self.seed_axis)
        if key not in _CHUNKS:  # one compiled program per config, method and length, shared by learners
            _CHUNKS[key] = make_chunk(self.cfg, self.method, length, self.seed_axis)
        return _CHUNKS[key]

    def learn(self, until: int, bar: Any = None) -> list[list[dict[str, Any]]]:
        rows: list[list[dict[str, Any]]] = [[] for _ in range(self.n)]
        fields = EpisodeStats._FIELDS
        while (t0 := self.num_timesteps) < until:
            length = min(CHUNK, until - t0)
            self.carry, records = self._chunk(length)(self.carry)
            done, sums, goal, betas = (np.asarray(x) for x in records)
            for i, k in zip(*np.nonzero(done)):
                row = {"step": int(t0 + i + 1), **{f: float(sums[i, k, j]) for j, f in enumerate(fields)}}
                for f in ("length", "collision_steps", "zone_steps"):
                    row[f] = int(row[f])
                rows[k].append({**row, "goal_reached": bool(goal[i, k]), "beta": float(betas[i])})
            if bar is not None:
                bar.update(length * self.n)
        return rows

    def _seed_part(self, k: int) -> Seed:
        return jax.tree.map(lambda x: x[k], self.carry.seeds)

    def save_snapshot(self, k: int, path: Path) -> None:
        import torch

        if self._template is None:
            self._template = sb3_policy(self.cfg)
        weights = to_sb3(self._seed_part(k).sac)
        self._template.load_state_dict({key: torch.from_numpy(np.array(v)) for key, v in weights.items()})
        save_policy(self._template, path)

    def save_checkpoint(self, k: int, folder: Path) -> None:
        folder = Path(folder)
        part, t = self._seed_part(k), self.num_timesteps
        np.savez(folder / "learner.npz", **_flat(part.sac))
        np.savez(folder / "env.npz", **{f: np.asarray(getattr(part.env, f)) for f in EnvState._fields})
        n = min(t, self.carry.buf.obs.shape[1])
        np.savez(folder / "buffer.npz", **{f: np.asarray(getattr(self.carry.buf, f)[k, :n]) for f in Buffer._fields})
        (folder / "state.json").write_text(json.dumps({"t": t, "n_updates": int(self.carry.n_updates)}))
