"""Time per state of the two CBF QP solvers, on batches of 1 and 10,000 states, in one run.

    python bench/cbf_solvers.py [--cvxpy-states 500]

cvxpy solves one QP per state, so its time per state does not depend on the batch; it is
measured on --cvxpy-states states of each batch (all of a batch of 1) to keep the run short.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from conftest import random_states  # noqa: E402

from guardrl.cbf import safe_action  # noqa: E402


def per_state(fn, n: int, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cvxpy-states", type=int, default=500)
    args = parser.parse_args()
    safe_action(**random_states(3, seed=0), solver="cvxpy")  # compile once, outside the timing
    print(f"{'batch':>7} {'closed_form s/state':>20} {'cvxpy s/state':>14} {'ratio':>9}")
    for batch in (1, 10_000):
        s = random_states(max(batch, 3), seed=1)
        s = {k: v[:batch] for k, v in s.items()}
        m = min(batch, args.cvxpy_states)
        sub = {k: v[:m] for k, v in s.items()}
        closed = per_state(lambda: safe_action(**s), batch, repeats=200 if batch == 1 else 20)
        ref = per_state(lambda: safe_action(**sub, solver="cvxpy"), m, repeats=5 if batch == 1 else 1)
        print(f"{batch:>7} {closed:>20.3e} {ref:>14.3e} {ref / closed:>9.0f}x")


if __name__ == "__main__":
    main()
