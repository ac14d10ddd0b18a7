"""Training throughput of the three backends on this machine, against the matmul peak, in one run.

    python bench/training_throughput.py [--steps 600] [--seeds 10 40] [--vmap]
    python bench/training_throughput.py --device cuda --seeds 10 40 400     (a GPU node: jax only)

For SB3's SAC (one seed), the torch vectorized backend and the jax backend (each with
--seeds seeds in one process), at [64, 64] and [256, 256] networks, on one thread (one core,
as a pipeline job runs): env steps per second per core (seed-steps for the stacked backends)
measured after warm-up (and, for jax, after compiling) with learning on (one gradient step per
env step, batch 256), each one's share of the arithmetic limit (matmul peak / FLOPs of one SAC
update), and the ratios to SB3 and to the vectorized backend. Issue 17's targets: jax at
[64, 64] at least 1.6x the vectorized backend with 10 seeds; at [256, 256], whichever is faster.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from guardrl.config import from_dict

OBS, ACT = 4, 1


def matmul_peak(size: int = 256, seconds: float = 2.0) -> float:
    """FLOP/s of a float32 ``size``^3 matmul on one thread (best of 5 timed blocks)."""
    a, b, out = torch.randn(size, size), torch.randn(size, size), torch.empty(size, size)
    best = 0.0
    for _ in range(5):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 5:
            torch.mm(a, b, out=out)
            n += 1
        best = max(best, 2 * size**3 * n / (time.perf_counter() - t0))
    return best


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=600, help="timed env steps per measurement")
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 40], help="seeds of the stacked backends")
    parser.add_argument("--device", default="cpu",
                        help="'cuda': only the jax backend, on a GPU (e.g. --device cuda --seeds 10 40 400)")
    parser.add_argument("--vmap", action="store_true",
                        help="also time the jax loop with the seeds vmap-ped (the GPU layout) on this CPU")
    args = parser.parse_args()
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
