"""Training throughput of the three backends on this machine, against the matmul peak, in one run.

    python bench/training_throughput.py [--steps 600] [--seeds 10 40] [--vmap]
    python bench/training_throughput.py --device cuda --seeds 10 40 400     (a GPU node: jax only)
    python bench/training_throughput.py --kernels [--rounds 2]      (the kernel pin's cost)
    python bench/training_throughput.py --side-by-side [--rounds 2] (two jax jobs at once: threads)

For SB3's SAC (one seed), the torch vectorized backend and the jax backend (each with
--seeds seeds in one process), at [64, 64] and [256, 256] networks, on one thread (one core,
as a pipeline job runs): env steps per second per core (seed-steps for the stacked backends)
measured after warm-up (and, for jax, after compiling) with learning on (one gradient step per
env step, batch 256), each one's share of the arithmetic limit (matmul peak / FLOPs of one SAC
update), and the ratios to SB3 and to the vectorized backend. Issue 17's targets: jax at
[64, 64] at least 1.6x the vectorized backend with 10 seeds; at [256, 256], whichever is faster.

``--kernels``: the cost of :mod:`guardrl.kernels`'s pin (every library held to AVX2 + FMA, XLA's
library fusions off, MKL's COMPATIBLE branch). Each backend at the laptop scale's [64, 64] (10
seeds for the stacked ones) is timed in a fresh process pinned and one with
``GUARDRL_KERNELS=native`` (the libraries' own kernels: the pin is read when they load, so one
process cannot time both), alternating, ``--rounds`` times; it prints each rate and pinned/native.

``--side-by-side``: two jax jobs (10 seeds, [64, 64]) started together, as ``snakemake -c2`` runs
them, with XLA's CPU pool of one thread per core (``PJRT_NPROC=<cores>``, XLA's default), of one
thread (``PJRT_NPROC=1``, the backend's), and of one thread with the seeds ``vmap``-ped
(``train.seed_axis: vmap``); seed-steps/s per job, alternating ``--rounds`` times.
"""

from __future__ import annotations

import guardrl  # noqa: F401  (first: guardrl.kernels pins the libraries as they load)

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from guardrl.config_loader import from_dict
from guardrl.kernels import PINNED_ENV

OBS, ACT = 4, 1


def timed_rate(op, flops: float, seconds: float = 2.0) -> float:
    """FLOP/s of ``op()``, ``flops`` a call: the best of 5 timed blocks of ``seconds / 5`` each."""
    best = 0.0
    for _ in range(5):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 5:
            op()
            n += 1
        best = max(best, flops * n / (time.perf_counter() - t0))
    return best


def matmul_peak(size: int = 256, seconds: float = 2.0) -> float:
    """FLOP/s of a float32 ``size``^3 matmul on one thread (best of 5 timed blocks)."""
    a, b, out = torch.randn(size, size), torch.randn(size, size), torch.empty(size, size)
    return timed_rate(lambda: torch.mm(a, b, out=out), 2 * size**3, seconds)


def update_flops(net_arch: list[int], batch: int = 256) -> float:
    """Matmul FLOPs of one SAC update: 8 network passes forward (actor on s and s', target twins
    on s', twins on (s, a) and on (s, a_pi)), and backward 2x forward for the twins' critic loss
    and the actor, 1x (input gradients only) for the twins in the actor loss: 16 passes in all."""
    def macs(sizes: list[int]) -> int:
        return sum(i * o for i, o in zip(sizes[:-1], sizes[1:]))
    actor = macs([OBS, *net_arch, 2 * ACT])
    q = macs([OBS + ACT, *net_arch, 1])
    forward = 2 * actor + 6 * q
    backward = 2 * 2 * q + 2 * actor + 2 * q
    return 2.0 * batch * (forward + backward)


def _cfg(net_arch: list[int], backend: str, steps: int, device: str = "cpu"):
    return from_dict({"sac": {"net_arch": net_arch}, "train": {"backend": backend, "total_steps": steps,
                                                                 "eval_every": steps, "checkpoint_every": steps,
                                                                 "device": device},
                      "values": {"fractions": [1.0]}})


def sb3_rate(net_arch: list[int], steps: int) -> float:
    """SB3 env steps/s with learning on (timed after the first 300 steps)."""
    from guardrl.backends.sb3 import SB3Learner

    learner = SB3Learner.build(_cfg(net_arch, "sb3", 300 + steps), "cbf_filter", [0])
    torch.set_num_threads(1)
    learner.learn(300)
    t0 = time.perf_counter()
    learner.learn(300 + steps)
    return steps / (time.perf_counter() - t0)


#: The laptop scale's T: the stacked backends' replay buffers are as large as in a laptop run.
LAPTOP_T = 120_000


def stacked_rate(backend: str, net_arch: list[int], steps: int, seeds: int, device: str = "cpu",
                 seed_axis: str | None = None) -> float:
    """Seed-steps/s of a stacked backend (vectorized or jax) with learning on, in a run of the
    laptop scale's length (buffer sizes included): the first ``steps`` steps warm up (and compile
    the jax program of that length), the next ``steps`` are timed. ``seed_axis`` (jax only):
    ``"vmap"`` times the GPU layout (seeds as one wide program) on this device."""
    from guardrl.backends import backend as learner_class

    learner = learner_class(backend).build(_cfg(net_arch, backend, LAPTOP_T, device), "cbf_filter",
                                           list(range(seeds)))
    if seed_axis:
        learner.seed_axis = seed_axis
    torch.set_num_threads(1)
    learner.learn(steps)
    t0 = time.perf_counter()
    learner.learn(2 * steps)
    return steps * seeds / (time.perf_counter() - t0)


def kernels_cost(rounds: int, steps: int) -> None:
    """Pinned against native kernels, each backend in fresh processes, alternating (see the docstring)."""
    cases = [("sb3", 1), ("vectorized", 10), ("jax", 10)]
    print(f"the kernel pin's cost, [64, 64], {steps} timed steps, {rounds} rounds alternating "
          "(seed-steps/s per job, one thread)")
    print(f"{'backend':<16} {'native':>10} {'pinned':>10} {'pinned/native':>14}")
    for backend, seeds in cases:
        rates: dict[str, list[float]] = {"native": [], "pinned": []}
        for _ in range(rounds):
            for setting in ("native", "pinned"):
                env = {k: v for k, v in os.environ.items() if k != "GUARDRL_KERNELS"}
                if setting == "native":
                    # the libraries' own choice: none of the pin's variables, as in a fresh shell
                    env = {k: v for k, v in env.items() if k not in (*PINNED_ENV, "XLA_FLAGS")}
                    env["GUARDRL_KERNELS"] = "native"
                out = subprocess.run([sys.executable, __file__, "--one", backend, str(seeds), "--steps", str(steps)],
                                     env=env, check=True, capture_output=True, text=True).stdout.split()
                assert out[1] == str(setting == "pinned"), f"{setting} run reports pinned={out[1]}"
                rates[setting].append(float(out[0]))
        native, pinned = (sum(v) / len(v) for v in (rates["native"], rates["pinned"]))
        label = f"{backend} ({seeds})"
        print(f"{label:<16} {native:>10.0f} {pinned:>10.0f} {pinned / native:>14.2f}   "
              f"(native {', '.join(f'{r:.0f}' for r in rates['native'])}; "
              f"pinned {', '.join(f'{r:.0f}' for r in rates['pinned'])})")


def side_by_side(rounds: int, steps: int) -> None:
    """Two jax jobs at once: XLA's pool at one thread per core, one thread, and one thread with the
    seeds vmap-ped (``train.seed_axis: vmap``); see the docstring."""
    cores = os.cpu_count() or 1
    print(f"two jax jobs side by side, 10 seeds each, [64, 64], {steps} timed steps, {rounds} rounds alternating")
    print(f"{'setting':<40} {'job 1':>8} {'job 2':>8} {'per job':>8}")
    settings = ((cores, "jax", "PJRT_NPROC=%d (XLA's), seeds mapped" % cores),
                (1, "jax", "PJRT_NPROC=1 (backend's), seeds mapped"),
                (1, "jax-vmap", "PJRT_NPROC=1, seeds vmap-ped"))
    for _ in range(rounds):
        for threads, backend, label in settings:
            env = {**os.environ, "PJRT_NPROC": str(threads)}
            procs = [subprocess.Popen([sys.executable, __file__, "--one", backend, "10", "--steps", str(steps)], env=env,
                                      stdout=subprocess.PIPE, text=True) for _ in range(2)]
            rates = [float(p.communicate()[0].split()[0]) for p in procs]
            print(f"{label:<40} {rates[0]:>8.0f} {rates[1]:>8.0f} {sum(rates) / 2:>8.0f}")


def one(backend: str, seeds: int, steps: int) -> None:
    """Print this process's rate for one backend at [64, 64], and whether its kernels are pinned."""
    from guardrl.kernels import pinned_here

    if backend == "sb3":
        rate = sb3_rate([64, 64], steps)
    elif backend == "jax-vmap":
        rate = stacked_rate("jax", [64, 64], steps, seeds, seed_axis="vmap")
    else:
        rate = stacked_rate(backend, [64, 64], steps, seeds)
    print(f"{rate:.1f} {pinned_here()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=600, help="timed env steps per measurement")
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 40], help="seeds of the stacked backends")
    parser.add_argument("--device", default="cpu",
                        help="'cuda': only the jax backend, on a GPU (e.g. --device cuda --seeds 10 40 400)")
    parser.add_argument("--vmap", action="store_true",
                        help="also time the jax loop with the seeds vmap-ped (the GPU layout) on this CPU")
    parser.add_argument("--kernels", action="store_true", help="the kernel pin's cost: pinned against native")
    parser.add_argument("--rounds", type=int, default=2, help="--kernels: alternating rounds")
    parser.add_argument("--side-by-side", action="store_true", help="two jax jobs at once: XLA's pool size")
    parser.add_argument("--one", nargs=2, metavar=("BACKEND", "SEEDS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        one(args.one[0], int(args.one[1]), args.steps)
        return
    if args.kernels:
        kernels_cost(args.rounds, args.steps)
        return
    if args.side_by_side:
        side_by_side(args.rounds, args.steps)
        return
    if args.device != "cpu":
        print(f"jax on {args.device}: seed-steps/s, learning on")
        for arch in ([64, 64], [256, 256]):
            for n in args.seeds:
                print(f"{str(arch):<10} {n:>4} seeds {stacked_rate('jax', arch, args.steps, n, args.device):>10.0f}")
        return
    torch.set_num_threads(1)
    peak = matmul_peak()
    print(f"matmul peak (256^3 float32, 1 thread): {peak / 1e9:.1f} GFLOP/s")
    print(f"{'net':<10} {'backend':<18} {'steps/s/core':>13} {'GFLOP/s':>8} {'of peak':>8} {'vs sb3':>7} "
          f"{'vs vectorized':>14}")
    for arch in ([64, 64], [256, 256]):
        flops = update_flops(arch)
        steps = args.steps if arch == [64, 64] else max(100, args.steps // 5)
        rates = {"sb3 (1 seed)": sb3_rate(arch, steps)}
        for n in args.seeds:
            for name in ("vectorized", "jax"):
                rates[f"{name} ({n})"] = stacked_rate(name, arch, steps, n)
            if args.vmap:
                rates[f"jax vmap ({n})"] = stacked_rate("jax", arch, steps, n, seed_axis="vmap")
        sb3 = rates["sb3 (1 seed)"]
        for name, rate in rates.items():
            seeds = name.split("(")[1].rstrip(")").split()[0]
            vec = rates.get(f"vectorized ({seeds})")
            ratio = f"{rate / vec:>14.2f}" if vec else f"{'':>14}"
            print(f"{str(arch):<10} {name:<18} {rate:>13.0f} {rate * flops / 1e9:>8.1f} {rate * flops / peak:>8.0%} "
                  f"{rate / sb3:>7.2f} {ratio}")
        print(f"{'':<10} arithmetic limit: {peak / flops:.0f} updates/s ({flops / 1e6:.0f} MFLOP per update)")


if __name__ == "__main__":
    main()
