"""Where one jax training step's time goes: a profile of the compiled SAC step, in one run.

    python bench/step_profile.py [--seeds 10] [--nets 64x64 256x256] [--steps 500] [--reps 3]
                                 [--out bench/out/step_profile.md]

For the jax backend (kernels pinned, one XLA thread, as a pipeline job runs; ``--seeds`` seeds
mapped in one program, CBF Decay at the laptop scale's settings and buffer size), per network:

- **the whole step**: the backend's own compiled chunk (:func:`guardrl.backends.jax_sac.make_chunk`)
  of ``--steps`` steps, learning on (one update of batch 256 per step), and the same chunk with
  learning off (``learning_starts`` past the run): the env step with its QP, the policy's forward
  pass, the exploration noise, the reset draw and the buffer insert. Their difference is the update.
- **the update, piece by piece**: each part of :func:`~guardrl.backends.jax_sac.sac_update` (and the
  minibatch gather before it) compiled alone, mapped over the seeds as the chunk maps them, looped
  ``--steps`` times inside one program (each iteration's inputs depend on the last one's output, so
  nothing is hoisted): random numbers, the gather, the entropy term, the target (actor on s' and
  target critics), the critics' forward and backward, the actor's forward and backward (through
  the updated critics), the three Adam steps, the Polyak update. Their sum against the whole
  update says what fusing them across parts wins or loses.
- **the loop's own cost**: a step that does nothing but carry a scalar through the same scan and
  seed map (the fixed cost of a step and of a seed, whatever it computes).
- **XLA's view** of the whole chunk (its compiled HLO): instructions, fusions, dots and custom
  calls, while loops, and its cost analysis (FLOPs and bytes accessed per step).

Every time is the best of ``--reps`` runs of the compiled program (after one untimed run that
compiles it), in microseconds per step for all seeds. Run it on an idle machine: the shares are
ratios measured in one run, the absolute times are this CPU's.
"""

from __future__ import annotations

import guardrl  # noqa: F401  (first: guardrl.kernels pins the libraries as they load)

import argparse
import re
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from jax import lax

from guardrl.backends import jax_sac as J
from guardrl.kernels import state as kernel_state
from guardrl.methods import spec
from guardrl.config_loader import from_dict

LAPTOP_T = 120_000
METHOD = "cbf_decay"


def _cfg(net: list[int], seeds: int, learning: bool = True):
    cfg = from_dict({"sac": {"net_arch": net}, "seeds": list(range(seeds)),
                     "train": {"backend": "jax", "total_steps": LAPTOP_T, "eval_every": LAPTOP_T,
                               "checkpoint_every": LAPTOP_T, "seeds_per_job": seeds},
                     "values": {"fractions": [1.0]}})
    return cfg if learning else replace(cfg, sac=replace(cfg.sac, learning_starts=10**9))


def _best(fn: Callable[[], Any], reps: int) -> float:
    jax.block_until_ready(fn())  # compiles (and warms) it
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t0)
    return best


def warm_carry(net: list[int], seeds: int, steps: int) -> tuple[Any, Any]:
    """A learner's carry past the warm-up (its buffer holding ``2 steps`` transitions), and the config."""
    cfg = _cfg(net, seeds)
    learner = J.JaxSACLearner.build(cfg, METHOD, list(range(seeds)))
    learner.learn(2 * steps)
    return cfg, learner.carry


def _looped(piece: Callable[[Any, Any], Any], steps: int) -> Callable[[Any, Any], Any]:
    """``piece(state, data)`` mapped over the seeds and looped ``steps`` times in one program; each
    iteration's data is nudged by a scalar of the last output and its keys folded with the iteration,
    so no iteration can be hoisted out of the loop."""
    def vary(x, acc, i):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            return jax.vmap(jax.random.fold_in, in_axes=(0, None))(x, i)
        return x + (acc * 1e-30).astype(x.dtype) if x.dtype == jnp.float32 else x

    def body(i, carry):
        state, data, acc = carry
        nudged = jax.tree.map(lambda x: vary(x, acc, i), data)
        out = lax.map(lambda x: piece(*x), (state, nudged))
        leaves = [jnp.sum(leaf).astype(jnp.float32) for leaf in jax.tree.leaves(out)]
        return state, data, acc + sum(leaves)
    return jax.jit(lambda state, data: lax.fori_loop(0, steps, body, (state, data, jnp.float32(0)))[2])


def pieces(cfg, carry) -> dict[str, tuple[Callable[[Any, Any], Any], Any, Any]]:
    """Each part of one update: name -> (piece(state, data), states, data), for every seed."""
    c = J._consts(cfg)
    s = cfg.sac
    adam = J._adam(c)
    upper = jnp.minimum(carry.t, carry.buf.obs.shape[1])
    keys = jax.vmap(jax.random.fold_in, in_axes=(0, None))(carry.seeds.keys[:, J._BATCH], carry.n_updates)
    data = jax.vmap(J.minibatch, in_axes=(0, 0, None, None))(carry.buf, keys, upper, s.batch_size)
    obs, actions, rewards, next_obs, dones, noise, noise_next = data
    sac = carry.seeds.sac
    target_q = jnp.zeros_like(rewards)
    alpha = jnp.ones((obs.shape[0],), jnp.float32)

    def rng(_, key):
        k_i, k_n = jax.random.split(key)
        return jax.random.randint(k_i, (s.batch_size,), 0, upper), jax.random.normal(k_n, (2, s.batch_size, 1))

    def gather(buf, key):
        return J.minibatch(J.Buffer(*buf), key, upper, s.batch_size)

    def entropy(st, d):
        obs, noise = d
        _, log_prob = J.sample(st.actor, obs, noise)
        target = lax.stop_gradient(log_prob[:, None] + c.target_entropy)
        return jax.value_and_grad(lambda la: -jnp.mean(la * target))(st.log_alpha)

    def target(st, d):
        next_obs, noise_next, rewards, dones = d
        next_actions, next_log_prob = J.sample(st.actor, next_obs, noise_next)
        next_q = jnp.min(J.q_values(st.target, next_obs, next_actions), axis=0) - next_log_prob[:, None]
        return rewards + (1 - dones) * c.gamma * next_q

    def critic(st, d):
        obs, actions, tq = d
        def loss(cr):
            q = J.q_values(cr, obs, actions)
            return 0.5 * (jnp.mean((q[0] - tq) ** 2) + jnp.mean((q[1] - tq) ** 2))
        return jax.value_and_grad(loss)(st.critic)

    def actor(st, d):
        obs, noise, a = d
        def loss(ac):
            actions_pi, lp = J.sample(ac, obs, noise)
            return jnp.mean(a * lp[:, None] - jnp.min(J.q_values(st.critic, obs, actions_pi), axis=0))
        return jax.value_and_grad(loss)(st.actor)

    def adams(st, grads):
        g_actor, g_critic, g_alpha = grads
        out = []
        for g, opt, params in ((g_actor, st.actor_opt, st.actor), (g_critic, st.critic_opt, st.critic),
                               (g_alpha, st.alpha_opt, st.log_alpha)):
            updates, new_opt = adam.update(g, opt, params)
            out.append((optax.apply_updates(params, updates), new_opt))
        return out

    def polyak(st, critic):
        return jax.tree.map(lambda t, w: t * (1 - c.tau) + w * c.tau, st.target, critic)

    def whole(st, d):
        return J.sac_update(c, st, *d)[0]

    grads = (sac.actor, sac.critic, sac.log_alpha)
    return {
        "random numbers (indices, noise)": (rng, jnp.zeros(obs.shape[0]), keys),
        "minibatch gather (with its random numbers)": (gather, tuple(carry.buf), keys),
        "entropy coefficient (log pi, alpha's gradient)": (entropy, sac, (obs, noise)),
        "target: actor on s', target critics": (target, sac, (next_obs, noise_next, rewards, dones)),
        "critics: forward and backward": (critic, sac, (obs, actions, target_q)),
        "actor: forward and backward (through the critics)": (actor, sac, (obs, noise, alpha)),
        "Adam: actor, critics, alpha": (adams, sac, grads),
        "Polyak (target critics)": (polyak, sac, sac.critic),
        "the whole update (sac_update)": (whole, sac, data),
    }


def dot_rate(rows: int, inner: int, cols: int, steps: int, reps: int) -> float:
    """FLOP/s of XLA's dot at one shape, ``(rows, inner) @ (inner, cols)``, looped in one program
    (each product feeds the next, so none is hoisted)."""
    w = jnp.full((inner, cols), 1e-3, jnp.float32)
    back = jnp.full((cols, inner), 1e-3, jnp.float32)
    program = jax.jit(lambda x: lax.fori_loop(0, steps, lambda _, x: (x @ w) @ back, x))
    return 2 * 2 * rows * inner * cols * steps / _best(lambda: program(jnp.ones((rows, inner), jnp.float32)), reps)


def loop_floor(seeds: int, steps: int, reps: int) -> tuple[float, float]:
    """Seconds per step of a scan that only carries a scalar, without and with a map over the seeds."""
    plain = jax.jit(lambda x: lax.scan(lambda c, _: (c + 1.0, None), x, None, length=steps)[0])
    mapped = jax.jit(lambda x: lax.scan(lambda c, _: (lax.map(lambda v: v + 1.0, c), None), x, None,
                                        length=steps)[0])
    return (_best(lambda: plain(jnp.float32(0)), reps) / steps,
            _best(lambda: mapped(jnp.zeros(seeds, jnp.float32)), reps) / steps)


def hlo_stats(program, carry, cfg) -> dict[str, float]:
    """Static counts in the chunk's optimised HLO (each instruction once, however often its loop
    runs), and XLA's cost analysis of one seed's update compiled alone (no loops: its counts are
    exact, where a while loop's body is counted once whatever its trip count)."""
    text = program.lower(carry).compile().as_text()
    c = J._consts(cfg)
    sac = jax.tree.map(lambda x: x[0], carry.seeds.sac)
    b, obs_dim = cfg.sac.batch_size, carry.buf.obs.shape[-1]
    data = (jnp.zeros((b, obs_dim)), jnp.zeros((b, 1)), jnp.zeros((b, 1)), jnp.zeros((b, obs_dim)),
            jnp.zeros((b, 1)), jnp.zeros((b, 1)), jnp.zeros((b, 1)))
    update = jax.jit(lambda st, d: J.sac_update(c, st, *d)[0]).lower(sac, data).compile()
    cost = update.cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    utext = update.as_text()
    return {
        "chunk: HLO instructions": len(re.findall(r"^\s+(?:ROOT )?%?[\w.-]+ = ", text, flags=re.M)),
        "chunk: fusions": len(re.findall(r" fusion\(", text)),
        "chunk: dots": len(re.findall(r" dot\(", text)),
        "chunk: while loops": len(re.findall(r" while\(", text)),
        "one update: HLO instructions": len(re.findall(r"^\s+(?:ROOT )?%?[\w.-]+ = ", utext, flags=re.M)),
        "one update: fusions": len(re.findall(r" fusion\(", utext)),
        "one update: dots": len(re.findall(r" dot\(", utext)),
        "one update: FLOPs": float(cost.get("flops", float("nan"))),
        "one update: bytes accessed": float(cost.get("bytes accessed", float("nan"))),
    }


def profile(net: list[int], seeds: int, steps: int, reps: int) -> list[str]:
    cfg, carry = warm_carry(net, seeds, steps)
    full = J.make_chunk(cfg, spec(METHOD), steps)
    # make_chunk donates its carry: time it on copies, so every run starts from the same state
    fresh = lambda: jax.tree.map(jnp.copy, carry)  # noqa: E731
    copy_time = _best(fresh, reps)
    whole = (_best(lambda: full(fresh()), reps) - copy_time) / steps
    cfg_off = _cfg(net, seeds, learning=False)
    off = J.make_chunk(cfg_off, spec(METHOD), steps)
    acting = (_best(lambda: off(fresh()), reps) - copy_time) / steps
    update = whole - acting
    rows = [("whole step (act, env, QP, reset, insert, update)", whole),
            ("act, env step with its QP, reset, buffer insert (learning off)", acting),
            ("update (whole minus learning off)", update)]
    parts = []
    for name, (piece, state, data) in pieces(cfg, carry).items():
        program = _looped(piece, steps)
        parts.append((name, _best(lambda: program(state, data), reps) / steps))
    floor, floor_mapped = loop_floor(seeds, steps, reps)
    hidden = max(net)
    at_shape = dot_rate(cfg.sac.batch_size, hidden, hidden, steps, reps)
    large = dot_rate(1024, 1024, 1024, 20, reps)
    stats = hlo_stats(jax.jit(lambda c: J.make_chunk(cfg, spec(METHOD), steps)(c)), fresh(), cfg)
    us = 1e6
    lines = [f"### jax, {net}, {seeds} seeds mapped, CBF Decay, laptop settings, kernels pinned: "
             f"{kernel_state()['pinned']}", "",
             f"{seeds / whole:,.0f} seed-steps/s; {whole * us:,.0f} us per step for all {seeds} seeds.", "",
             "| part | us per step (all seeds) | share of the whole step |", "| --- | ---: | ---: |"]
    lines += [f"| {name} | {t * us:,.1f} | {t / whole:.1%} |" for name, t in rows]
    lines += ["", "The update, piece by piece (each compiled alone, mapped over the seeds):", "",
              "| piece | us per step (all seeds) | share of the update | share of the whole step |",
              "| --- | ---: | ---: | ---: |"]
    lines += [f"| {name} | {t * us:,.1f} | {t / update:.1%} | {t / whole:.1%} |" for name, t in parts]
    split = sum(t for name, t in parts if not name.startswith(("the whole", "random numbers")))
    lines += [f"| sum of the pieces (gather to Polyak) | {split * us:,.1f} | {split / update:.1%} | "
              f"{split / whole:.1%} |", "",
              f"The loop's own cost: {floor * us:.2f} us per step for an empty scan step, {floor_mapped * us:.2f} us "
              f"with an empty map over {seeds} seeds ({(floor_mapped - floor) / seeds * us:.2f} us per seed).", "",
              f"Arithmetic: one update is {stats['one update: FLOPs'] / 1e6:.1f} MFLOP (XLA's count), so the whole "
              f"step runs at {stats['one update: FLOPs'] * seeds / whole / 1e9:.1f} GFLOP/s and the update alone at "
              f"{stats['one update: FLOPs'] * seeds / update / 1e9:.1f}; per dot of the update, "
              f"{update / seeds / max(stats['one update: dots'], 1) * us:.2f} us. XLA's own dot, alone, at the "
              f"update's main shape ({cfg.sac.batch_size} x {hidden} @ {hidden} x {hidden}): {at_shape / 1e9:.1f} "
              f"GFLOP/s; at 1024 x 1024 @ 1024 x 1024: {large / 1e9:.1f} GFLOP/s. The update runs at "
              f"{stats['one update: FLOPs'] * seeds / update / at_shape:.0%} of the first.", "",
              "XLA's view (optimised HLO; the update's cost analysis):", "",
              "| count | value |", "| --- | ---: |"]
    lines += [f"| {k} | {v:,.0f} |" for k, v in stats.items()]
    return lines + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--nets", nargs="+", default=["64x64", "256x256"])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    lines = [f"# One jax training step, profiled ({jax.devices()[0].device_kind}, jax {jax.__version__})", ""]
    for net in args.nets:
        lines += profile([int(x) for x in net.split("x")], args.seeds, args.steps, args.reps)
        print("\n".join(lines[-40:]), flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
