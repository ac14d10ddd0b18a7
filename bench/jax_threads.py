"""How many threads a jax training job keeps busy, and its context switches, in one run.

    python bench/jax_threads.py [--seconds 20] [--seeds 10]

Starts a jax training job of the laptop scale's shape ([64, 64], --seeds seeds in one process,
learning on) once per setting, lets it compile and warm up, then samples ``/proc/<pid>/task/*``
over --seconds: the threads that used more than 5% of a core, the process's CPU use in cores,
its context switches per second and its seed-steps per second (from the snapshot steps). The
settings: the backend as it runs (``jax_cpu_enable_async_dispatch`` off: the calling thread runs
each chunk) and with JAX's default asynchronous dispatch (a second thread runs it while the
first waits).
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

JOB = """
import guardrl, sys, time, jax
if sys.argv[1] != "default":
    jax.config.update("jax_cpu_enable_async_dispatch", sys.argv[1] == "async")
from guardrl.backends import backend
from guardrl.config_loader import from_dict
cfg = from_dict({"sac": {"net_arch": [64, 64]}, "train": {"backend": "jax", "total_steps": 120000,
                 "eval_every": 12000, "checkpoint_every": 24000}})
learner = backend("jax").build(cfg, "cbf_filter", list(range(int(sys.argv[2]))))
learner.learn(2000)
print("warm", flush=True)
t = 2000
while True:
    t0 = time.perf_counter(); learner.learn(t + 1000); t += 1000
    print(f"rate {1000 * int(sys.argv[2]) / (time.perf_counter() - t0):.0f}", flush=True)
"""


def _ticks(pid: int) -> dict[int, int]:
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        out[int(task.name)] = int(fields[11]) + int(fields[12])  # utime + stime
    return out


def _switches(pid: int) -> int:
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        for line in (task / "status").read_text().splitlines():
            if line.endswith("ctxt_switches:") or "ctxt_switches" in line:
                total += int(line.split()[1])
    return total


def measure(setting: str, seeds: int, seconds: float) -> dict[str, float]:
    """One job of ``setting``: busy threads, cores used, context switches/s, seed-steps/s."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "job.py"
        script.write_text(JOB)
        proc = subprocess.Popen([sys.executable, str(script), setting, str(seeds)], stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "warm"
            hz = os.sysconf("SC_CLK_TCK")
            t0, ticks0, sw0 = time.perf_counter(), _ticks(proc.pid), _switches(proc.pid)
            time.sleep(seconds)
            t1, ticks1, sw1 = time.perf_counter(), _ticks(proc.pid), _switches(proc.pid)
            rates = []
            proc.kill()
            rates = [float(line.split()[1]) for line in proc.stdout if line.startswith("rate")]
        finally:
            proc.kill()
            proc.wait()
    used = {tid: (ticks1.get(tid, 0) - ticks0.get(tid, 0)) / hz / (t1 - t0) for tid in ticks1}
    return {"busy threads": sum(u > 0.05 for u in used.values()), "threads": len(ticks1),
            "cores used": sum(used.values()), "busiest": max(used.values()),
            "switches/s": (sw1 - sw0) / (t1 - t0), "seed-steps/s": sum(rates[1:]) / max(len(rates) - 1, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    print(f"one jax job, {args.seeds} seeds, [64, 64], sampled {args.seconds:.0f} s after warm-up")
    print(f"{'setting':<28} {'threads':>8} {'busy':>5} {'cores':>6} {'busiest':>8} {'switches/s':>11} "
          f"{'seed-steps/s':>13}")
    for setting, label in (("default", "the backend as it is"), ("sync", "async dispatch off"),
                           ("async", "async dispatch on")):
        m = measure(setting, args.seeds, args.seconds)
        print(f"{label:<28} {m['threads']:>8} {m['busy threads']:>5} {m['cores used']:>6.2f} {m['busiest']:>8.2f} "
              f"{m['switches/s']:>11.0f} {m['seed-steps/s']:>13.0f}")


if __name__ == "__main__":
    main()
