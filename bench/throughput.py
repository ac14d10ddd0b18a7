"""Training and evaluation throughput on this machine, to size the pipeline's scales.

    python bench/throughput.py [--steps 3000]

Trains each method for --steps environment steps at SB3's SAC defaults (256x256 nets, one
gradient step per env step, learning from step 100), one torch thread, as a pipeline job
runs; then evaluates the last snapshot (15 episodes x 2 modes). Prints env steps per second
of each, and their ratios to plain SAC, measured in this one run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from guardrl.config_loader import from_dict
from guardrl.evaluate import evaluate_run
from guardrl.methods import METHODS
from guardrl.train import train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    cfg = from_dict({"train": {"total_steps": args.steps, "eval_every": args.steps, "checkpoint_every": args.steps},
                     "values": {"fractions": [1.0]}})
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for method in METHODS:
            t0 = time.perf_counter()
            run = train(cfg, method, 0, Path(tmp) / method, progress=False)
            t_train = time.perf_counter() - t0
            t0 = time.perf_counter()
            table = evaluate_run(run, cfg, progress=False)
            t_eval = time.perf_counter() - t0
            rows.append((method, args.steps / t_train, table["length"].sum() / t_eval, t_eval))
    base = rows[0][1]
    print(f"{'method':<11} {'train steps/s':>14} {'vs sac':>7} {'eval steps/s':>13} {'eval s/snapshot':>16}")
    for method, tr, ev, te in rows:
        print(f"{method:<11} {tr:>14.1f} {tr / base:>7.2f} {ev:>13.0f} {te:>16.1f}")


if __name__ == "__main__":
    main()
