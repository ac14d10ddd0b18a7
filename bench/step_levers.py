"""What could make the jax SAC step twice as fast, measured in one run: the levers, and the ceiling.

    python bench/step_levers.py [--seeds 10] [--steps 300] [--reps 3] [--rounds 2]
                                [--out bench/out/step_levers.md]

Issue 43 asks for the jax backend's rate per job at [64, 64] at 2x, keeping the bits promised on
every x86-64-v3 CPU. :mod:`bench.step_profile` found the update at 98% of the step and running at
73% of XLA's own pinned dot at the update's main shape. This benchmark measures, at [64, 64] and
[256, 256] (``--seeds`` seeds mapped, batch 256, the laptop scale's settings, one XLA thread):

- **the update as it is** (:func:`guardrl.backends.jax_sac.sac_update`, mapped over the seeds and
  looped ``--steps`` times in one program, as :mod:`step_profile` compiles a piece);
- **the critics stacked**: the two Q-networks as one batched network (their first layers as one
  dot on the shared input, the later layers as one batched dot), the lever JAX SAC implementations
  use for critic ensembles; and whether its numbers are the same bits as the update's;
- **the ceiling**: XLA's dot alone at the update's main shape and at 256^3, NumPy's matmul (OpenBLAS) at
  512^3, and the update itself,
  each in a fresh process with the kernels pinned (AVX2 + FMA, XLA's library fusions off) and with
  ``GUARDRL_KERNELS=native`` (this CPU's own ISA and XLA's YNNPACK fusions), alternating
  ``--rounds`` times. The native rows say what the cross-CPU promise costs on this CPU; they are
  not a mode the pipeline offers for published runs.

Every time is the best of ``--reps`` runs of a compiled program. Run it on an idle machine: the
ratios are measured in one run; the absolute rates are this CPU's.
"""

from __future__ import annotations

import guardrl  # noqa: F401  (first: guardrl.kernels pins the libraries as they load)

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

sys.path.insert(0, str(Path(__file__).resolve().parent))
from step_profile import _best, _looped, dot_rate, pieces, warm_carry  # noqa: E402
from training_throughput import timed_rate  # noqa: E402

from guardrl.backends import jax_sac as J  # noqa: E402
from guardrl.kernels import state as kernel_state  # noqa: E402

WHOLE = "the whole update (sac_update)"


def q_values_stacked(critic: J.Params, obs: jax.Array, action: jax.Array) -> jax.Array:
    """Both Q-networks as one: ``(2, B, 1)``, the same function as :func:`J.q_values`."""
    x = jnp.concatenate([obs, action], axis=-1)
    n = J._n_layers(critic, "qf0.")
    for i in range(n):
        w = jnp.stack([critic[f"qf{q}.{2 * i}.weight"] for q in range(2)])  # (2, out, in)
        b = jnp.stack([critic[f"qf{q}.{2 * i}.bias"] for q in range(2)])[:, None, :]
        x = (jnp.einsum("bi,qoi->qbo", x, w) if i == 0 else jnp.einsum("qbi,qoi->qbo", x, w)) + b
        if i < n - 1:
            x = jax.nn.relu(x)
    return x


def update_flops(cfg: Any, carry: Any) -> float:
    """One seed's update in FLOPs, as XLA's cost analysis counts them."""
    c = J._consts(cfg)
    _, state, data = pieces(cfg, carry)[WHOLE]
    one = jax.tree.map(lambda x: x[0], (state, data))
    cost = jax.jit(lambda st, d: J.sac_update(c, st, *d)[0]).lower(*one).compile().cost_analysis()
    return float((cost[0] if isinstance(cost, list) else cost)["flops"])


def blas_rate(size: int = 512, seconds: float = 2.0) -> float:
    """FLOP/s of NumPy's float32 ``size``^3 matmul (OpenBLAS on one thread; its Haswell kernel where
    pinned), best of 5."""
    a, b = np.random.default_rng(0).random((2, size, size), dtype=np.float32)
    out = np.empty((size, size), np.float32)
    return timed_rate(lambda: np.matmul(a, b, out=out), 2 * size**3, seconds)


def update_time(cfg: Any, carry: Any, steps: int, reps: int, stacked: bool) -> tuple[float, Any]:
    """Seconds per update for all seeds from the warm ``carry``, and one update's new state (for the bits)."""
    piece, state, data = pieces(cfg, carry)[WHOLE]
    original = J.q_values
    J.q_values = q_values_stacked if stacked else original
    try:
        program = _looped(piece, steps)
        seconds = _best(lambda: program(state, data), reps) / steps
        once = jax.jit(lambda st, d: lax.map(lambda x: piece(*x), (st, d)))(state, data)
    finally:
        J.q_values = original
    return seconds, jax.block_until_ready(once)


def same_bits(a: Any, b: Any) -> bool:
    return all(bool(jnp.array_equal(x, y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


def child(net: list[int], seeds: int, steps: int, reps: int) -> None:
    """One process's rates (its kernels as the environment set them), as JSON on stdout."""
    update, _ = update_time(*warm_carry(net, seeds, steps), steps, reps, stacked=False)
    h = net[0]
    out = {"pinned": kernel_state()["pinned"], "update_s": update,
           "dot_main": dot_rate(256, h, h, steps, reps), "dot_256": dot_rate(256, 256, 256, steps // 4 or 1, reps),
           "blas_512": blas_rate()}
    print(json.dumps(out))


def ceiling(net: list[int], seeds: int, steps: int, reps: int, rounds: int) -> dict[str, list[dict]]:
    runs: dict[str, list[dict]] = {"pinned": [], "native": []}
    for _ in range(rounds):
        for kind in runs:
            env = {**os.environ, "GUARDRL_KERNELS": kind, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
            env.pop("XLA_FLAGS", None)
            cmd = [sys.executable, __file__, "--child", "x".join(map(str, net)), "--seeds", str(seeds),
                   "--steps", str(steps), "--reps", str(reps)]
            res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            runs[kind].append(json.loads(res.stdout.strip().splitlines()[-1]))
    return runs


def report(net: list[int], seeds: int, steps: int, reps: int, rounds: int) -> list[str]:
    cfg, carry = warm_carry(net, seeds, steps)  # both updates from the same state
    base, base_state = update_time(cfg, carry, steps, reps, stacked=False)
    stacked, stacked_state = update_time(cfg, carry, steps, reps, stacked=True)
    runs = ceiling(net, seeds, steps, reps, rounds)
    best = {k: {m: (min(r[m] for r in v) if m == "update_s" else max(r[m] for r in v))
                for m in ("update_s", "dot_main", "dot_256", "blas_512")} for k, v in runs.items()}
    h = net[0]
    lines = [f"### [{', '.join(map(str, net))}], {seeds} seeds mapped, batch 256",
             "",
             "| update | us per update (all seeds) | seed-updates/s | vs as it is | same bits |",
             "| --- | ---: | ---: | ---: | --- |",
             f"| as it is (pinned) | {base * 1e6:,.1f} | {seeds / base:,.0f} | 1.00 | yes |",
             f"| critics stacked (pinned) | {stacked * 1e6:,.1f} | {seeds / stacked:,.0f} | "
             f"{base / stacked:.2f} | {'yes' if same_bits(base_state, stacked_state) else 'no'} |",
             "",
             f"The ceiling, each kernel choice in fresh processes, {rounds} rounds alternating (best of the rounds; "
             "each round's value in brackets):",
             "",
             "| kernels | update, seed-updates/s | XLA dot 256 x " f"{h} @ {h} x {h}, GFLOP/s | XLA dot 256^3, GFLOP/s "
             "| NumPy (OpenBLAS) 512^3, GFLOP/s |",
             "| --- | ---: | ---: | ---: | ---: |"]
    def each(rs: list[dict], key: str, f) -> str:
        return ", ".join(f(r[key]) for r in rs)

    for kind, rs in runs.items():
        rate = lambda v: f"{seeds / v:,.0f}"  # noqa: E731
        gflops = lambda v: f"{v / 1e9:.1f}"  # noqa: E731
        lines.append(f"| {kind} | {rate(best[kind]['update_s'])} ({each(rs, 'update_s', rate)}) | "
                     f"{gflops(best[kind]['dot_main'])} ({each(rs, 'dot_main', gflops)}) | "
                     f"{gflops(best[kind]['dot_256'])} ({each(rs, 'dot_256', gflops)}) | "
                     f"{gflops(best[kind]['blas_512'])} ({each(rs, 'blas_512', gflops)}) |")
    lines += ["", f"native / pinned: update {best['pinned']['update_s'] / best['native']['update_s']:.2f}x, "
                  f"main dot {best['native']['dot_main'] / best['pinned']['dot_main']:.2f}x, "
                  f"256^3 dot {best['native']['dot_256'] / best['pinned']['dot_256']:.2f}x.", ""]
    flops = update_flops(cfg, carry)
    rate = flops * seeds / best["pinned"]["update_s"]
    ceiling_rate = max(best["pinned"]["blas_512"], best["pinned"]["dot_256"], best["pinned"]["dot_main"])
    lines += [f"One update is {flops / 1e6:.1f} MFLOP (XLA's count): pinned, the update runs at {rate / 1e9:.1f} GFLOP/s. "
              f"The fastest pinned (AVX2 + FMA) matmul measured here runs at {ceiling_rate / 1e9:.1f} GFLOP/s: "
              f"an update made of nothing but that matmul would be {ceiling_rate / rate:.2f}x today's; "
              f"2x today's needs {2 * rate / 1e9:.1f} GFLOP/s, {2 * rate / ceiling_rate:.2f}x that ceiling.", ""]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--nets", nargs="+", default=["64x64", "256x256"])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child([int(n) for n in args.child.split("x")], args.seeds, args.steps, args.reps)
        return
    cpu = guardrl.kernels._cpu_model()
    lines = [f"# The jax step's levers and its ceiling ({cpu}, jax {jax.__version__})", ""]
    for net in args.nets:
        sizes = [int(n) for n in net.split("x")]
        steps = max(1, args.steps * 64 // max(sizes))  # fewer steps for wider networks ([256, 256]: a quarter)
        lines += report(sizes, args.seeds, steps, args.reps, args.rounds)
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
